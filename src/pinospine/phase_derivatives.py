"""Derivatives of a phase's fixed point by implicit differentiation (issue 17's stride gradients,
phase level; docs/numerics.md, "Derivatives of a fixed point").

A fixed point solves ``c(q1(q0, v0, tau, T)) = target`` for the start velocity ``v0`` (flight:
every end coordinate; stance: the tree's ``n - 2`` end angles) of the *discrete* Runge–Kutta
map at the phase's fixed number of steps. With ``D = d[q1; v1]/d[q0, v0, tau, h]`` from
:meth:`pinospine.kernel.base.Kernel.flow` (exact derivatives of that map), the implicit function
theorem gives, with ``A = dq1/dv0``,

    dv0 = A^-1 (d target - dq1/dq0 dq0 - dq1/dtau dtau - dq1/dT dT)
    dv1 = dv1/dq0 dq0 + dv1/dv0 dv0 + dv1/dtau dtau + dv1/dT dT

in the phase system's coordinates. Thesis coordinates follow: the flight map is linear
(``q_pin = P q``); a stance's thesis base velocity is the base frame's velocity on the tree rooted
at the pinned foot, ``J_base(q) v``, whose derivative by ``q`` is Pinocchio's
``getFrameVelocityDerivatives``. The stance foot's ground point does not enter a velocity (the
tree is translation-invariant), so a stance's derivatives by the base coordinates of its ends are
zero: a stance end moves with its angles, the base following the pinned foot.

These are the exact derivatives of what :func:`pinospine.solve_fixed_point` converges to, up to
its tolerance (1e-10 m, rad on the end configuration), for the same number of integration steps;
the step count is a whole number chosen from the duration (:func:`pinospine.phases.n_steps_for`),
so across a duration where it changes the solved velocity jumps by the integration error
(~1e-9) and no derivative describes that jump.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from . import _checks
from .derivative_workspace import workspace
from .fixed_points import FixedPoint
from .phases import check_phase, engine, n_steps_for

_XZ = (0, 2)


@dataclass(frozen=True, eq=False)
class FixedPointDerivatives:
    """Derivatives of a fixed point's start and end velocities (thesis coordinates) with respect to
    its inputs, in the column order ``[q_start (n), q_end (n), duration (1), joint torques (nj)]``
    (the torques in ``model.joints`` order, N·m; the columns of :attr:`columns`).

    Attributes
    ----------
    phase : str
    qd0, qd1 : (n,) ndarray
        The fixed point's start and end velocities (m/s, rad/s), as the shot gives them.
    d_qd0, d_qd1 : (n, 2n + 1 + nj) ndarray
        Their derivatives: per m or rad of a configuration entry, per second of duration, per
        N·m of a joint torque.
    n_steps : int
        The integration steps the derivatives hold for.
    columns : tuple of str
        The name of each column: ``start:<coordinate>``, ``end:<coordinate>``, ``duration``,
        ``torque:<joint>``.
    """

    phase: str
    qd0: np.ndarray
    qd1: np.ndarray
    d_qd0: np.ndarray
    d_qd1: np.ndarray
    n_steps: int
    columns: tuple[str, ...]


def torque_matrix(model, phase: str) -> np.ndarray:
    """The phase system's generalized force per N·m of each public joint torque, ``(n_sys, nj)``
    (the map is linear: column ``j`` is the system torque of a unit torque on joint ``j``).
    Built once per model (:mod:`pinospine.derivative_workspace`) and returned read-only."""
    return workspace(model).torque_matrices[check_phase(phase)]


def fixed_point_derivatives(model, fp: FixedPoint, q_start, q_end, torques=None, *,
                            max_step: float | None = None, flow=None) -> FixedPointDerivatives:
    """The exact derivatives of a converged fixed point (:func:`pinospine.solve_fixed_point`)
    with respect to its start and end configurations, its duration and its joint torques.

    Parameters
    ----------
    model : QuadrupedModel
    fp : FixedPoint
        Converged, of ``model``; its ``phase`` and ``duration`` are used.
    q_start, q_end : array_like (n,)
        The thesis configurations it was solved between (m, rad).
    torques : dict, optional
        The constant joint torques it was solved with ``{joint: N*m}``.
    max_step : float, optional
        The largest integration step it was solved with (s): the number of steps follows from it
        and the duration, as in the solve.
    flow : pinospine.kernel.base.Flow, optional
        The phase's shot from the fixed point's start with its derivatives, when the caller has
        it (``kernel.flow`` at the solve's step count; a different count is refused).

    Returns
    -------
    FixedPointDerivatives
    """
    if not isinstance(fp, FixedPoint):
        raise TypeError(f"fp must be a FixedPoint, got {type(fp).__name__}")
    if not fp.converged:
        raise ValueError(f"fp must be a converged fixed point; this one did not converge: {fp.reason}")
    phase = check_phase(fp.phase)
    q_start = _checks.vector("q_start", q_start, model.n)
    q_end = _checks.vector("q_end", q_end, model.n)
    tq = _checks.torques("torques", torques, model.joints)
    eng = engine(model)
    system = eng.systems[phase]
    tau = eng.system_torque(phase, tq)
    steps = n_steps_for(fp.duration, max_step, phase)
    n, nj = model.n, len(model.joints)
    q0s, _target = system.conditions(q_start, q_end)
    v0s = system.velocity(fp.qd0)
    if flow is None:
        f = eng.kernel.flow(phase, q0s, v0s, tau, fp.duration, steps)
    elif flow.n_steps != steps:
        raise ValueError(f"flow: integrated in {flow.n_steps} steps, the fixed point in {steps}")
    else:
        f = flow
    m = len(q0s)
    D = f.D
    B = torque_matrix(model, phase)  # system torque per joint torque
    # inputs in system coordinates: dq0s, dtarget (m each), dT (1), dtau_joints (nj)
    width = 2 * m + 1 + nj
    rhs = np.zeros((m, width))
    rhs[:, m:2 * m] = np.eye(m)
    rhs[:, :m] = -D[:m, :m]
    rhs[:, 2 * m] = -f.d_duration[:m]
    rhs[:, 2 * m + 1:] = -D[:m, 2 * m:3 * m] @ B
    dv0 = np.linalg.solve(D[:m, m:2 * m], rhs)
    dv1 = D[m:, m:2 * m] @ dv0
    dv1[:, :m] += D[m:, :m]
    dv1[:, 2 * m] += f.d_duration[m:]
    dv1[:, 2 * m + 1:] += D[m:, 2 * m:3 * m] @ B
    # thesis inputs -> system inputs, and system outputs -> thesis outputs
    if system.foot is None:
        P, Pinv = model.cmap.P, model.cmap.P_inv
        In = np.zeros((width, 2 * n + 1 + nj))
        In[:m, :n] = P
        In[m:2 * m, n:2 * n] = P
        In[2 * m:, 2 * n:] = np.eye(1 + nj)
        d0, d1 = Pinv @ dv0 @ In, Pinv @ dv1 @ In
        qd0, qd1 = fp.qd0, Pinv @ f.v1
    else:
        st = system.st
        In = np.zeros((width, 2 * n + 1 + nj))
        In[:m, 2:n] = st.S
        In[m:2 * m, n + 2:2 * n] = st.S
        In[2 * m:, 2 * n:] = np.eye(1 + nj)
        d0 = _stance_thesis(st, q0s, v0s, np.eye(m, width), dv0) @ In
        d1 = _stance_thesis(st, f.q1, f.v1, np.eye(m, width, m), dv1) @ In
        qd0, qd1 = fp.qd0, st.to_thesis(f.q1, f.v1, np.zeros(2))[1]
    names = model.coordinates
    columns = tuple([f"start:{c}" for c in names] + [f"end:{c}" for c in names] + ["duration"]
                    + [f"torque:{j}" for j in model.joints])
    return FixedPointDerivatives(phase, np.asarray(qd0, dtype=float), np.asarray(qd1, dtype=float), d0, d1, steps,
                                 columns)


def _stance_thesis(st, q_tree: np.ndarray, v_tree: np.ndarray, dq: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """Derivative of a stance state's thesis velocity ``[J_base(q) v (x, z); S^-1 v]`` given the
    tree state's derivatives ``dq, dv`` ((n-2, k) each)."""
    mdl, data = st.model, st.data
    fid = st.frames["base"]
    pin.computeForwardKinematicsDerivatives(mdl, data, q_tree, v_tree, np.zeros_like(v_tree))
    dvel_dq, dvel_dv = pin.getFrameVelocityDerivatives(mdl, data, fid, pin.LOCAL_WORLD_ALIGNED)
    # Pinocchio differentiates the spatial velocity at a point held fixed while q moves; the base
    # point moves with q (dp/dq = J_lin), which adds omega x J_lin to the linear part (measured:
    # without it the derivative is off by the size of the velocity; with it 4e-11 of central
    # differences of getFrameVelocity)
    J = pin.getFrameJacobian(mdl, data, fid, pin.LOCAL_WORLD_ALIGNED)
    omega = J[3:] @ v_tree
    lin_q = dvel_dq[:3] + np.cross(omega, J[:3].T).T
    lin_q, lin_v = lin_q[_XZ, :], dvel_dv[_XZ, :]
    return np.vstack([lin_q @ dq + lin_v @ dv, st.S_inv @ dv])


__all__ = ["FixedPointDerivatives", "fixed_point_derivatives", "torque_matrix"]
