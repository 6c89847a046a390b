"""The numerical core: shoot an unconstrained Pinocchio system over a phase.

Every phase of a gait is an unconstrained Pinocchio system with Euclidean coordinates —
the flight model (planar root, all joints 1-DoF) or a stance tree rooted at the pinned
foot (:mod:`pinospine.stance_models`) — driven by gravity and constant joint torques. The
kernel interface is one call per phase::

    shoot(system, q0, v0, tau, duration, n_steps, sensitivities)
        -> Shot(q1, v1, dq1_dv0, dv1_dv0)

integrating ``qdd = aba(q, v, tau)`` with a fixed-step explicit Runge–Kutta method of
Butcher tableau ``(A, b, c)``. The sensitivities are the *exact* derivatives of the discrete
Runge–Kutta map with respect to ``v0``, propagated stage by stage with Pinocchio's analytic
``computeABADerivatives`` — so a Newton iteration on them converges quadratically to the
fixed point of the discrete map, which is within the integrator's accuracy of the exact one.

:class:`PythonKernel` is the reference implementation (numpy + Pinocchio calls); a compiled
kernel with the same interface can replace it without touching callers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin


@dataclass(frozen=True, eq=False)
class Tableau:
    """Explicit Runge–Kutta Butcher tableau (``A`` strictly lower triangular)."""

    name: str
    order: int
    A: np.ndarray
    b: np.ndarray
    c: np.ndarray

    @property
    def stages(self) -> int:
        return len(self.b)


def _rk4() -> Tableau:
    A = np.zeros((4, 4))
    A[1, 0] = A[2, 1] = 0.5
    A[3, 2] = 1.0
    return Tableau("rk4", 4, A, np.array([1, 2, 2, 1]) / 6.0, np.array([0.0, 0.5, 0.5, 1.0]))


def _dop853() -> Tableau:
    # The 12-stage, 8th-order propagating formula of Dormand & Prince's DOP853 (Hairer,
    # Norsett & Wanner, Solving ODEs I, 2nd ed.), used here with a fixed step; the numbers are
    # read from SciPy's copy of the published tableau rather than retyped.
    from scipy.integrate._ivp import dop853_coefficients as co

    s = 12
    return Tableau("dop853", 8, np.array(co.A[:s, :s], dtype=float), np.array(co.B, dtype=float),
                   np.array(co.C[:s], dtype=float))


TABLEAUS = {"rk4": _rk4, "dop853": _dop853}


def tableau(name: str) -> Tableau:
    """A named tableau: ``"rk4"`` (classic, 4 stages) or ``"dop853"`` (8th order, 12 stages)."""
    if name not in TABLEAUS:
        raise ValueError(f"tableau must be one of {', '.join(TABLEAUS)}; got {name!r}")
    return TABLEAUS[name]()


@dataclass(frozen=True, eq=False)
class Shot:
    """End state of a shot and its sensitivities to the initial velocity (Pinocchio coordinates)."""

    q1: np.ndarray
    v1: np.ndarray
    dq1_dv0: np.ndarray | None
    dv1_dv0: np.ndarray | None


class PythonKernel:
    """Reference kernel: fixed-step explicit Runge–Kutta around Pinocchio's ABA.

    Parameters
    ----------
    systems : dict
        ``{name: pinocchio.Model}``; each model must have ``nq == nv`` (1-DoF joints only).
    method : Tableau
        The Runge–Kutta tableau.
    """

    name = "python"

    def __init__(self, systems: dict[str, pin.Model], method: Tableau):
        self.method = method
        self.systems = {}
        for key, model in systems.items():
            if model.nq != model.nv:
                raise ValueError(f"system {key!r}: the kernel needs Euclidean coordinates (nq == nv)")
            self.systems[key] = (model, model.createData())
        self.calls = 0  # Pinocchio dynamics calls made (ABA or ABA derivatives)

    def shoot(self, system: str, q0: np.ndarray, v0: np.ndarray, tau: np.ndarray, duration: float,
              n_steps: int, sensitivities: bool = True) -> Shot:
        """Integrate ``system`` from ``(q0, v0)`` for ``duration`` s in ``n_steps`` equal steps."""
        model, data = self.systems[system]
        n = model.nv
        s = self.method.stages
        h = duration / n_steps
        x = np.concatenate([q0, v0]).astype(float)
        K = np.zeros((s, 2 * n))
        Phi = dK = None
        if sensitivities:
            Phi = np.zeros((2 * n, n))
            Phi[n:] = np.eye(n)
            dK = np.zeros((s, 2 * n, n))
        aba = pin.aba
        dab = pin.computeABADerivatives
        with np.errstate(all="ignore"):  # a diverging Newton iterate may overflow: reported, not warned
            x, Phi = self._steps(model, data, x, Phi if sensitivities else None, K,
                                 dK if sensitivities else None, tau, h, n_steps, aba, dab)
        self.calls += n_steps * s
        if sensitivities:
            return Shot(x[:n].copy(), x[n:].copy(), Phi[:n].copy(), Phi[n:].copy())
        return Shot(x[:n].copy(), x[n:].copy(), None, None)

    def _steps(self, model, data, x, Phi, K, dK, tau, h, n_steps, aba, dab):
        n = model.nv
        A, b = self.method.A, self.method.b
        s = len(b)
        sensitivities = Phi is not None
        if sensitivities:
            dK2 = dK.reshape(s, 2 * n * n)  # stage derivatives as rows: one BLAS call per combination
            Jf = np.zeros((n, 2 * n))  # [d a/d q, d a/d v] of the current stage
        for _ in range(n_steps):
            for i in range(s):
                a_i = A[i, :i]
                X = x + h * (a_i @ K[:i]) if i else x
                q, v = X[:n], X[n:]
                K[i, :n] = v
                if sensitivities:
                    dab(model, data, q, v, tau)
                    K[i, n:] = data.ddq
                    dX = Phi + (h * (a_i @ dK2[:i])).reshape(2 * n, n) if i else Phi
                    Jf[:, :n] = data.ddq_dq
                    Jf[:, n:] = data.ddq_dv
                    dK[i, :n] = dX[n:]
                    dK[i, n:] = Jf @ dX
                else:
                    K[i, n:] = aba(model, data, q, v, tau)
            x = x + h * (b @ K)
            if sensitivities:
                Phi = Phi + (h * (b @ dK2)).reshape(2 * n, n)
        return x, Phi

    def samples(self, system: str, Q: np.ndarray, V: np.ndarray, tau: np.ndarray, points: np.ndarray,
                force_joint: int = -1) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Outputs along the states ``Q, V`` (k, n) of ``system`` (its own coordinates).

        Parameters
        ----------
        points : (p, 4) array
            Points fixed to bodies, rows ``(joint, x, y, z)``: the local position (m) in that
            joint's frame (a Pinocchio frame's ``placement.translation`` and ``parentJoint``).
        force_joint : int
            With a joint index >= 1: also the spatial force transmitted through that joint to its
            body under the accelerations ABA gives for ``tau`` (RNEA of those accelerations).

        Returns
        -------
        P, Pd : (k, 3p) ndarray
            World positions (m) and world-aligned linear velocities (m/s) of the points.
        F : (k, 6) ndarray or None
            ``[linear (N); angular (N*m)]`` of that force in world-aligned axes at the joint.
        """
        model, data = self.systems[system]
        Q, V, points = np.asarray(Q, dtype=float), np.asarray(V, dtype=float), np.asarray(points, dtype=float)
        k, p = len(Q), len(points)
        joints = [int(j) for j in points[:, 0]]
        local = [points[r, 1:] for r in range(p)]
        P, Pd = np.empty((k, 3 * p)), np.empty((k, 3 * p))
        F = np.empty((k, 6)) if force_joint > 0 else None
        for i in range(k):
            if F is not None:
                a = pin.aba(model, data, Q[i], V[i], tau)
                pin.rnea(model, data, Q[i], V[i], a)
            pin.forwardKinematics(model, data, Q[i], V[i])  # placements, velocities (data.f untouched)
            for r in range(p):
                M, v = data.oMi[joints[r]], data.v[joints[r]]
                P[i, 3 * r:3 * r + 3] = M.rotation @ local[r] + M.translation
                Pd[i, 3 * r:3 * r + 3] = M.rotation @ (v.linear + np.cross(v.angular, local[r]))
            if F is not None:
                R, f = data.oMi[force_joint].rotation, data.f[force_joint]
                F[i, :3], F[i, 3:] = R @ f.linear, R @ f.angular
        return P, Pd, F

    def com_and_points(self, system: str, Q: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centre of mass ``C`` (k, 3) and world positions ``P`` (k, 3p) of body points (rows
        ``(joint, x, y, z)`` as in :meth:`samples`) at configurations ``Q`` (k, nq) of ``system``
        (its own coordinates), all in metres, world frame."""
        model, data = self.systems[system]
        Q, points = np.asarray(Q, dtype=float), np.asarray(points, dtype=float)
        joints = [int(j) for j in points[:, 0]]
        C, P = np.empty((len(Q), 3)), np.empty((len(Q), 3 * len(points)))
        for i, q in enumerate(Q):
            C[i] = pin.centerOfMass(model, data, q)  # also places every joint (data.oMi)
            for r, j in enumerate(joints):
                M = data.oMi[j]
                P[i, 3 * r:3 * r + 3] = M.rotation @ points[r, 1:] + M.translation
        return C, P

    def trajectory(self, system: str, q0: np.ndarray, v0: np.ndarray, tau: np.ndarray, duration: float,
                   n_steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """States at every step: ``t`` (k+1,), ``Q`` (k+1, n), ``V`` (k+1, n)."""
        model, data = self.systems[system]
        n = model.nv
        A, b = self.method.A, self.method.b
        s = len(b)
        h = duration / n_steps
        x = np.concatenate([q0, v0]).astype(float)
        X_all = np.empty((n_steps + 1, 2 * n))
        X_all[0] = x
        K = np.zeros((s, 2 * n))
        for k in range(n_steps):
            for i in range(s):
                X = x + h * (A[i, :i] @ K[:i]) if i else x
                K[i, :n] = X[n:]
                K[i, n:] = pin.aba(model, data, X[:n], X[n:], tau)
            x = x + h * (b @ K)
            X_all[k + 1] = x
        self.calls += n_steps * s
        t = np.linspace(0.0, duration, n_steps + 1)
        return t, X_all[:, :n].copy(), X_all[:, n:].copy()
