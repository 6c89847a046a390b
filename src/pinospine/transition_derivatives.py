"""Derivatives of a transition's impulses (issue 17's stride gradients, transition level;
docs/numerics.md, "Derivatives of a transition").

A transition's impulses ``X`` solve ``C(q) X = P^T M(P q) P (qd+ - qd-)`` (thesis coordinates,
``q_pin = P q``; :meth:`pinospine.QuadrupedModel.transition_impulses`): at a stance transition
``C = [joint columns, J_foot(q)^T (x, z), ankle column]`` is square; at mid-flight ``C`` is the
constant joint columns and ``X`` their least-squares solution ``L rhs``, ``L = (C^T C)^-1 C^T``.
Differentiating,

    C dX = P^T (d(M a)/dq_pin - d(J_foot^T F)/dq_pin) P dq + P^T M P (dqd+ - dqd-)

with ``a = P (qd+ - qd-)`` and ``F`` the foot force in ``X``. Both derivatives by the
configuration come from Pinocchio: ``d(M a)/dq`` is ``computeRNEADerivatives`` of the gravity-free
model at zero velocity (:func:`pinospine.derivative_workspace.mass_matrix_products`; the
Coriolis term is quadratic in the velocity, so its derivative vanishes there); ``d(J^T F)/dq_k = Jdot(q, e_k)^T F`` with
``getFrameJacobianTimeVariation`` (a Jacobian's time variation along a unit velocity is its
directional derivative). The ankle column (the shank's world rotation row) and the joint
columns do not depend on ``q`` in the plane.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from . import _checks
from .coordinates import FEET
from .derivative_workspace import mass_matrix_products, workspace
from .models import _FOOT_INDEX

_LWA = pin.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True, eq=False)
class TransitionDerivatives:
    """A transition's impulses and their derivatives (thesis coordinates).

    Attributes
    ----------
    impulses : (k,) ndarray
        The joint torque impulses (``model.joints`` order, N·m·s), then at a stance transition
        the foot's force impulse ``Fx, Fz`` (N·s) and the ankle impulse (N·m·s): the entries of
        :class:`pinospine.TransitionImpulses` in that order.
    d_q, d_qd_before, d_qd_after : (k, n) ndarray
        Their derivatives by the configuration (per m, rad) and by the velocities before and after
        (per m/s, rad/s).
    names : tuple of str
        The name of each impulse: the joint names, then ``force_x``, ``force_z``, ``ankle``.
    columns : (n, k) ndarray
        The impulse columns ``C(q)`` (:meth:`pinospine.QuadrupedModel.impulse_columns`).
    foot_jacobian : (2, n) ndarray or None
        At a stance transition, the foot's world ``x, z`` velocity per thesis velocity (the
        transposed force columns of ``C``); None at mid-flight.
    foot_jacobian_derivatives : (nv, 3, nv) ndarray or None
        At a stance transition, ``dJ/dq_k`` of the foot frame's world-aligned linear Jacobian in
        Pinocchio coordinates (``[k]`` is its time variation along the unit velocity ``e_k``):
        ``d(J(q) v)/dq = einsum("kij,j->ik", dJ, v)``. None at mid-flight.
    """

    impulses: np.ndarray
    d_q: np.ndarray
    d_qd_before: np.ndarray
    d_qd_after: np.ndarray
    names: tuple[str, ...]
    columns: np.ndarray | None = None
    foot_jacobian: np.ndarray | None = None
    foot_jacobian_derivatives: np.ndarray | None = None


def transition_derivatives(model, q, qd_before, qd_after, foot: str | None = None) -> TransitionDerivatives:
    """The impulses of a velocity jump and their exact derivatives.

    Parameters
    ----------
    model : QuadrupedModel
    q : array_like (n,)
        Thesis configuration at the transition (m, rad).
    qd_before, qd_after : array_like (n,)
        Thesis velocities before and after (m/s, rad/s).
    foot : {"rear", "front"} or None
        The stance foot the transition acts through, or None at mid-flight (joint impulses only;
        least squares, as :meth:`pinospine.QuadrupedModel.transition_impulses`).

    Returns
    -------
    TransitionDerivatives
    """
    n = model.n
    q = _checks.vector("q", q, n)
    qd_b = _checks.vector("qd_before", qd_before, n)
    qd_a = _checks.vector("qd_after", qd_after, n)
    if foot is not None and foot not in FEET:
        raise ValueError(f"foot must be one of {', '.join(FEET)} or None; got {foot!r}")
    calls = model._calls
    if foot is not None and calls is not None:
        # the compiled path (cpp/kernel/model_calls.hpp, ModelCalls.transition_derivatives): the same
        # Pinocchio calls in one C++ call; the Python below is its reference (tests/test_gradient_calls.py)
        try:
            X, d_q, d_v, C, dJ = calls.transition_derivatives(q, qd_b, qd_a, _FOOT_INDEX[foot])
        except (TypeError, ValueError):  # a non-finite entry: the Python path propagates it
            pass
        else:
            nv, nj = len(q), len(model.joints)
            return TransitionDerivatives(X, d_q, -d_v, d_v.copy(),
                                         tuple(model.joints) + ("force_x", "force_z", "ankle"), C,
                                         C[:, nj:nj + 2].T, dJ.reshape(nv, 3, nv))
    P = model.cmap.P
    ws = workspace(model)
    mdl, data = model.pin_model, ws.data
    qp = P @ q
    Ma, dMa_dq, M = mass_matrix_products(ws, qp, P @ (qd_a - qd_b))
    MP = P.T @ M @ P
    rhs = P.T @ Ma
    nj = len(model.joints)
    if foot is None:
        L = model._joint_lstsq  # (C^T C)^-1 C^T of the constant joint columns C, as transition_impulses
        X = L @ rhs
        d_q = L @ P.T @ dMa_dq @ P
        d_v = L @ MP
        names = tuple(model.joints)
        C, Jf, dJ = np.array(model.cmap.joint_columns, dtype=float), None, None
    else:
        C = model._impulse_columns(qp, foot)
        X = np.linalg.solve(C, rhs)
        fid = model.foot_frame[foot]
        F6 = np.zeros(6)
        F6[[0, 2]] = X[nj:nj + 2]
        dJ = np.empty((mdl.nv, 3, mdl.nv))
        e = np.zeros(mdl.nv)
        for k in range(mdl.nv):
            e[:] = 0.0
            e[k] = 1.0
            pin.computeJointJacobiansTimeVariation(mdl, data, qp, e)
            pin.updateFramePlacement(mdl, data, fid)
            dJ[k] = pin.getFrameJacobianTimeVariation(mdl, data, fid, _LWA)[:3]
        H = np.einsum("kij,i->jk", dJ, F6[:3])  # H[:, k] = dJ_k^T F: d(J^T F)/dq_k at fixed F
        Jf = C[:, nj:nj + 2].T
        d_q, d_v = np.split(np.linalg.solve(C, np.hstack([P.T @ (dMa_dq - H) @ P, MP])), 2, axis=1)
        names = tuple(model.joints) + ("force_x", "force_z", "ankle")
    return TransitionDerivatives(np.asarray(X, dtype=float), d_q, -d_v, d_v.copy(), names, C, Jf, dJ)


__all__ = ["TransitionDerivatives", "transition_derivatives"]
