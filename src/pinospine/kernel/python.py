"""The reference kernel (:class:`PythonKernel`): numpy and Pinocchio's Python bindings, one
Pinocchio call at a time — the implementation every compiled function is tested against
(:mod:`pinospine.kernel.base` has the interface)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .base import Flow, Kernel, Shot, Tableau


class PythonKernel(Kernel):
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

    def flow(self, system: str, q0: np.ndarray, v0: np.ndarray, tau: np.ndarray, duration: float,
             n_steps: int, grid: bool = False) -> Flow:
        """:meth:`shoot` with the full derivative ``D = d[q1; v1]/d[q0, v0, tau, h]`` of the
        discrete map (:class:`~pinospine.kernel.base.Flow`): each stage ``X_i = x + h sum_j
        A_ij K_j`` differentiates to ``F + h sum_j A_ij dK_j`` plus ``sum_j A_ij K_j`` in the
        ``h`` column, and ``dK_i = [dX_v; a_q dX_q + a_v dX_v + Minv dtau]``."""
        model, data = self.systems[system]
        n, s = model.nv, self.method.stages
        A, b = self.method.A, self.method.b
        w = 3 * n + 1
        h = duration / n_steps
        x = np.concatenate([q0, v0]).astype(float)
        tau = np.asarray(tau, dtype=float)
        F = np.zeros((2 * n, w))
        F[:, : 2 * n] = np.eye(2 * n)
        K = np.zeros((s, 2 * n))
        dK = np.zeros((s, 2 * n, w))
        Q = V = G = None
        if grid:
            Q, V, G = np.empty((n_steps + 1, n)), np.empty((n_steps + 1, n)), np.empty((n_steps + 1, 2 * n, w))
            Q[0], V[0], G[0] = x[:n], x[n:], F
        with np.errstate(all="ignore"):
            for step in range(n_steps):
                for i in range(s):
                    X, dX = x.copy(), F.copy()
                    for j in range(i):
                        if A[i, j] != 0.0:
                            X += h * A[i, j] * K[j]
                            dX += h * A[i, j] * dK[j]
                            dX[:, -1] += A[i, j] * K[j]
                    ddq_dq, ddq_dv, minv = pin.computeABADerivatives(model, data, X[:n], X[n:], tau)
                    K[i, :n], K[i, n:] = X[n:], data.ddq
                    dK[i, :n] = dX[n:]
                    dK[i, n:] = ddq_dq @ dX[:n] + ddq_dv @ dX[n:]
                    dK[i, n:, 2 * n: 3 * n] += minv
                for i in range(s):
                    if b[i] != 0.0:
                        x = x + h * b[i] * K[i]
                        F = F + h * b[i] * dK[i]
                        F[:, -1] += b[i] * K[i]
                if grid:
                    Q[step + 1], V[step + 1], G[step + 1] = x[:n], x[n:], F
        self.calls += n_steps * s
        return Flow(x[:n].copy(), x[n:].copy(), F, int(n_steps), Q, V, G)

    def momentum_rate_directions(self, system: str, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dq: np.ndarray,
                                 dv: np.ndarray, dtau: np.ndarray) -> np.ndarray:
        """:meth:`pinospine.kernel.base.Kernel.momentum_rate_directions` with Pinocchio's Python calls."""
        model, data = self.systems[system]
        q, v, tau = (np.asarray(a, dtype=float) for a in (q, v, tau))
        ddq_dq, ddq_dv, minv = pin.computeABADerivatives(model, data, q, v, tau)
        ddq_dq, ddq_dv, minv, a = np.array(ddq_dq), np.array(ddq_dv), np.array(minv), data.ddq.copy()
        _, dhd_dq, dhd_dv, dhd_da = pin.computeCentroidalDynamicsDerivatives(model, data, q, v, a)
        Ha = dhd_da[:3]
        out = (dhd_dq[:3] + Ha @ ddq_dq) @ dq + (dhd_dv[:3] + Ha @ ddq_dv) @ dv + (Ha @ minv) @ dtau
        return out[[0, 2]]

    def point_velocity_directions(self, system: str, q: np.ndarray, v: np.ndarray, point: np.ndarray,
                                  dq: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """:meth:`pinospine.kernel.base.Kernel.point_velocity_directions` with Pinocchio's Python calls."""
        model, data = self.systems[system]
        point = np.asarray(point, dtype=float).reshape(-1)
        j, r = int(point[0]), point[1:4]
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        pin.computeForwardKinematicsDerivatives(model, data, q, v, np.zeros(model.nv))
        Vq, Vv = pin.getJointVelocityDerivatives(model, data, j, pin.LOCAL)
        J = pin.getJointJacobian(model, data, j, pin.LOCAL_WORLD_ALIGNED)
        R = data.oMi[j].rotation
        vw = R @ (data.v[j].linear + np.cross(data.v[j].angular, r))
        rx, vwx = pin.skew(r), pin.skew(vw)
        Lq = R @ (Vq[:3] - rx @ Vq[3:]) - vwx @ J[3:]
        Lv = R @ (Vv[:3] - rx @ Vv[3:])
        return (Lq @ np.asarray(dq, dtype=float) + Lv @ np.asarray(dv, dtype=float))[[0, 2]]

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

    def newton(self, system: str, q0: np.ndarray, target: np.ndarray, duration: float, n_steps: int,
               tau: np.ndarray, v: np.ndarray, tol: float, max_iter: int, max_backtracks: int, probe: bool,
               contraction: float, jacobian0: np.ndarray | None = None) -> tuple:
        """:func:`newton_loop` on this kernel's shots."""
        return newton_loop(self, system, q0, target, duration, n_steps, tau, v, tol, max_iter, max_backtracks, probe,
                           contraction, jacobian0)

    def jumps(self, system: str, Qt: np.ndarray, Vb: np.ndarray, Va: np.ndarray, foot: np.ndarray, P: np.ndarray,
              JC: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, ...]:
        """Row by row what the compiled ``jumps`` computes (the same Pinocchio algorithms:
        CRBA, joint Jacobians, centroidal momentum, kinetic energy; least squares at mid-flight,
        a square solve at a stance transition). See
        :meth:`pinospine.kernel.compiled.CompiledKernel.jumps` for the arrays."""
        model, data = self.systems[system]
        Qt, Vb, Va = (np.asarray(a, dtype=float) for a in (Qt, Vb, Va))
        k, n = Qt.shape
        nj = JC.shape[1]
        X, W = np.full((k, n), np.nan), np.full((k, n), np.nan)
        H, Vf, E = np.zeros((k, 3)), np.full((k, 4), np.nan), np.empty((k, 2))
        pts = np.asarray(points, dtype=float)
        for i in range(k):
            q, vb, va = P @ Qt[i], P @ Vb[i], P @ Va[i]
            M = pin.crba(model, data, q).copy()
            M = np.triu(M) + np.triu(M, 1).T
            rhs = P.T @ (M @ (va - vb))
            mean = 0.5 * (Vb[i] + Va[i])
            r = int(foot[i])
            if r < 0:
                x = np.linalg.lstsq(JC, rhs, rcond=None)[0]
                X[i, :nj] = x
                W[i, :nj] = x * (JC.T @ mean)
                hb = pin.computeCentroidalMomentum(model, data, q, vb)
                hb_lin, hb_ang = hb.linear.copy(), hb.angular.copy()
                ha = pin.computeCentroidalMomentum(model, data, q, va)
                H[i] = [ha.linear[0] - hb_lin[0], ha.linear[2] - hb_lin[2], -(ha.angular[1] - hb_ang[1])]
            else:
                j = int(pts[r, 0])
                pin.computeJointJacobians(model, data, q)
                Jj = pin.getJointJacobian(model, data, j, pin.LOCAL_WORLD_ALIGNED)
                arm = data.oMi[j].rotation @ pts[r, 1:]
                Jlin = Jj[:3] - pin.skew(arm) @ Jj[3:]
                cols = np.column_stack([JC, Jlin[0] @ P, Jlin[2] @ P, -(Jj[4] @ P)])
                x = np.linalg.solve(cols, rhs)
                X[i] = x
                W[i] = x * (cols.T @ mean)
                Vf[i] = [cols[:, nj] @ Vb[i], cols[:, nj + 1] @ Vb[i], cols[:, nj] @ Va[i], cols[:, nj + 1] @ Va[i]]
            E[i] = [pin.computeKineticEnergy(model, data, q, vb), pin.computeKineticEnergy(model, data, q, va)]
        return X, H, Vf, E, W

    def nearest_rows(self, F: np.ndarray, norms: np.ndarray, x: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The table lookup's ranking in numpy: rank by ``|f|^2 - 2 f.x`` (rounding ~1e-16
        ``|f|^2``), then exact squared distances of the ``4 k`` best."""
        return nearest_rows_numpy(F, norms, x, k)


def nearest_rows_numpy(F: np.ndarray, norms: np.ndarray, x: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`PythonKernel.nearest_rows` (also the lookup when no kernel is at hand)."""
    m = len(F)
    if m == 0:
        return np.empty(0, dtype=np.int64), np.empty(0)
    if m > 4 * k + 8:
        approx = F @ x
        approx *= -2.0
        approx += norms
        cand = np.argpartition(approx, 4 * k)[: 4 * k]
    else:
        cand = np.arange(m)
    diff = F[cand] - x
    d2 = np.einsum("ij,ij->i", diff, diff)
    order = np.argsort(d2)[:k]
    return cand[order], d2[order]


def _broyden(work: np.ndarray, dr: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """Broyden's ("good") rank-one update: the Jacobian exact along the step ``dv`` taken."""
    return work + np.outer(dr - work @ dv, dv) / float(dv @ dv)


def newton_loop(kernel, system: str, q0: np.ndarray, target: np.ndarray, duration: float, n_steps: int,
                tau: np.ndarray, v: np.ndarray, tol: float, max_iter: int, max_backtracks: int, probe: bool,
                contraction: float, jacobian0: np.ndarray | None = None) -> tuple:
    """The chord Newton of :func:`pinospine.fixed_points.newton` in Python, shot by shot
    through ``kernel.shoot`` (any kernel's: the reference loop the compiled one is tested
    against). Returns the tuple of :meth:`pinospine.kernel.base.Kernel.newton` (no grid)."""
    v = np.array(v, dtype=float)
    shots = 0
    if probe or jacobian0 is not None:
        shot = kernel.shoot(system, q0, v, tau, duration, n_steps, False)
        shots += 1
        r = shot.q1 - target
        norm = float(np.max(np.abs(r)))
        if norm <= tol:
            work = None if jacobian0 is None else np.array(jacobian0, dtype=float)
            return (v, True, norm, 0, 0, shot.q1, shot.v1, shots, None, math.inf, None, None, work)
    if jacobian0 is not None:
        jac, work = None, np.array(jacobian0, dtype=float)  # chord steps from the start
        fresh = False
        jac_norm = math.inf
    else:
        shot = kernel.shoot(system, q0, v, tau, duration, n_steps, True)
        shots += 1
        jac = work = shot.dq1_dv0  # jac: the last computed Jacobian; work: the one iterated with
        fresh = True  # jac was computed at the current iterate v
        r = shot.q1 - target
        norm = float(np.max(np.abs(r)))
        jac_norm = norm
    it = 0
    growth = 0
    prev_step = math.inf

    def result(ok: bool, code: int = 0) -> tuple:
        return (v, ok, norm, it, code, shot.q1, shot.v1, shots, jac, jac_norm, None, None, work)

    while True:
        if not math.isfinite(norm):
            return result(False, 1)  # the phase blew up (non-finite state)
        if norm <= tol:
            return result(True)
        if it >= max_iter:
            return result(False, 2)  # no convergence in max_iter iterations
        try:
            dv = np.linalg.solve(work, -r)
        except np.linalg.LinAlgError:
            return result(False, 3)  # singular Jacobian
        if not fresh:  # chord step: one plain shot
            v_new = v + dv
            s_new = kernel.shoot(system, q0, v_new, tau, duration, n_steps, False)
            shots += 1
            r_new = s_new.q1 - target
            n_new = float(np.max(np.abs(r_new)))
            if math.isfinite(n_new) and (n_new <= tol or n_new <= contraction * norm):
                # Broyden's rank-one update makes the kept Jacobian exact along the step taken
                # (superlinear convergence on plain shots); not on the converging step, whose
                # residual change is mostly rounding
                if n_new > tol:
                    work = _broyden(work, r_new - r, dv)
                v, shot, r, norm = v_new, s_new, r_new, n_new
                it += 1
                continue
            if math.isfinite(n_new) and n_new < norm:  # accepted, but the Jacobian is refreshed there
                v, norm = v_new, n_new
                it += 1
            # fresh Jacobian at the current iterate, then a full Newton step
            shot = kernel.shoot(system, q0, v, tau, duration, n_steps, True)
            shots += 1
            jac, fresh = shot.dq1_dv0, True
            work = jac
            r = shot.q1 - target
            norm = jac_norm = float(np.max(np.abs(r)))
            continue
        step = float(np.max(np.abs(dv)))
        growth = growth + 1 if step > prev_step else 0
        if growth >= 3:
            return result(False, 4)  # diverging (§3.2.1's test)
        prev_step = step
        lam = 1.0
        for _ in range(max_backtracks):
            v_new = v + lam * dv
            # a full step is checked with a plain shot (it usually starts a run of chord steps);
            # a damped one needs the Jacobian where it lands
            full = lam == 1.0
            s_new = kernel.shoot(system, q0, v_new, tau, duration, n_steps, not full)
            shots += 1
            r_new = s_new.q1 - target
            n_new = float(np.max(np.abs(r_new)))
            if math.isfinite(n_new) and (n_new < (1.0 - 1e-4 * lam) * norm or n_new <= tol):
                break
            lam *= 0.5
        else:
            return result(False, 5)  # line search found no decrease
        if full:  # Broyden's update along the step, as in the chord steps
            if n_new > tol:
                work = _broyden(work, r_new - r, dv)
        else:
            jac, jac_norm = s_new.dq1_dv0, n_new
            work = jac
        v, shot, r, norm = v_new, s_new, r_new, n_new
        fresh = not full
        it += 1


__all__ = ["PythonKernel", "nearest_rows_numpy", "newton_loop"]
