"""The kernel interface: what every phase kernel computes, and the pieces they share.

Every phase of a gait is an unconstrained Pinocchio system with Euclidean coordinates —
the flight model (planar root, all joints 1-DoF) or a stance tree rooted at the pinned
foot (:mod:`pinospine.stance_models`) — driven by gravity and constant joint torques.
:class:`Kernel` is the interface (one call per phase, per solve, per batch of samples or
jumps); :class:`~pinospine.kernel.python.PythonKernel` is the reference implementation
(numpy + Pinocchio calls) and :class:`~pinospine.kernel.compiled.CompiledKernel` the same in
C++ (``tests/test_compiled_kernel.py`` runs the same cases through both).

Integration is a fixed-step explicit Runge–Kutta method of Butcher tableau ``(A, b, c)``;
the sensitivities are the *exact* derivatives of the discrete Runge–Kutta map with respect to
the initial velocity, propagated stage by stage with Pinocchio's analytic
``computeABADerivatives`` — so a Newton iteration on them converges quadratically to the
fixed point of the discrete map, which is within the integrator's accuracy of the exact one.
"""

from __future__ import annotations

import abc
import os
from dataclasses import dataclass

import numpy as np


def kernel_choice() -> str:
    """The kernel the user asked for: ``PINOSPINE_KERNEL`` (``auto``, ``compiled`` or
    ``python``; default ``auto``), read here and nowhere else."""
    return os.environ.get("PINOSPINE_KERNEL", "auto").lower() or "auto"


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



@dataclass(frozen=True, eq=False)
class Flow:
    """A shot with the *full* first derivatives of the discrete Runge–Kutta map (Pinocchio
    coordinates of the phase's system; :meth:`Kernel.flow`).

    ``D`` is ``d[q1; v1] / d[q0, v0, tau, h]``, shape ``(2n, 3n + 1)``, with ``h = duration /
    n_steps`` the step; the views below name its blocks. With ``grid``, ``Q, V`` ``(k + 1, n)``
    and ``G`` ``(k + 1, 2n, 3n + 1)`` hold every grid point's state and derivative (point ``j``
    lies at time ``j h``, so its derivative by the duration at fixed ``n_steps`` is its ``h``
    column over ``k``)."""

    q1: np.ndarray
    v1: np.ndarray
    D: np.ndarray
    n_steps: int
    Q: np.ndarray | None = None
    V: np.ndarray | None = None
    G: np.ndarray | None = None

    @property
    def d_state(self) -> np.ndarray:
        """``d[q1; v1] / d[q0; v0]`` (2n, 2n)."""
        return self.D[:, : 2 * len(self.q1)]

    @property
    def d_tau(self) -> np.ndarray:
        """``d[q1; v1] / d tau`` (2n, n), per N·m (or N) of the system's generalized force."""
        n = len(self.q1)
        return self.D[:, 2 * n: 3 * n]

    @property
    def d_duration(self) -> np.ndarray:
        """``d[q1; v1] / d duration`` (2n,) at a fixed number of steps, per second."""
        return self.D[:, -1] / self.n_steps


@dataclass(frozen=True, eq=False)
class FixedPointDirections:
    """A converged fixed point's derivatives along ``W`` input directions
    (:meth:`Kernel.fixed_point_directions`; the phase system's coordinates).

    ``Q, V`` ``(K + 1, n)``: the states on the grid of ``n_steps = K`` steps from the fixed
    point's start; ``dQ, dV`` ``(K + 1, n, W)``: their derivatives along the directions; ``dq1, dv1``
    ``(n, W)``: the derivatives of ``q1, v1`` ``(n,)``, the solve's end state (on the solve's own
    grid: ``Q[-1], V[-1]`` and ``dQ[-1], dV[-1]`` when the two grids are one); ``dv0`` ``(n, W)``:
    the start velocity's."""

    Q: np.ndarray
    V: np.ndarray
    dQ: np.ndarray
    dV: np.ndarray
    q1: np.ndarray
    v1: np.ndarray
    dq1: np.ndarray
    dv1: np.ndarray
    dv0: np.ndarray
    n_steps: int


class Kernel(abc.ABC):
    """What a phase kernel computes (system names: ``flight``, ``front_stance``,
    ``rear_stance``; every array in the system's own, Pinocchio, coordinates)."""

    name: str
    method: Tableau

    @abc.abstractmethod
    def shoot(self, system: str, q0: np.ndarray, v0: np.ndarray, tau: np.ndarray, duration: float,
              n_steps: int, sensitivities: bool = True) -> Shot:
        """Integrate ``system`` from ``(q0, v0)`` for ``duration`` s in ``n_steps`` equal steps."""

    @abc.abstractmethod
    def flow(self, system: str, q0: np.ndarray, v0: np.ndarray, tau: np.ndarray, duration: float,
             n_steps: int, grid: bool = False) -> Flow:
        """The shot of :meth:`shoot` with the exact derivatives of the discrete map with respect
        to the initial state, the torques and the step (:class:`Flow`); with ``grid`` also at
        every grid point."""

    def fixed_point_directions(self, system: str, q0: np.ndarray, v0: np.ndarray, tau: np.ndarray, duration: float,
                               n_steps: int, dq0: np.ndarray, dtarget: np.ndarray, B: np.ndarray,
                               dtorque: np.ndarray, dduration: np.ndarray,
                               grid_steps: int | None = None) -> FixedPointDirections:
        """A converged fixed point ``q1(q0, v0, tau, T) = target`` differentiated along ``W``
        directions of its inputs (the stride gradients' phase step,
        :func:`pinospine.stride_gradients.stride_gradients`): with ``D`` of :meth:`flow` over
        ``n_steps``, ``dv0 = A^-1 (dtarget - dq1/dq0 dq0 - dq1/dtau B dtorque - dq1/dT dduration)``
        (``A = dq1/dv0``; the implicit function theorem, as
        :func:`pinospine.phase_derivatives.fixed_point_derivatives`), then every grid point's
        ``dX_k = G_k [dq0; dv0; B dtorque; dduration / steps]`` on a grid of ``grid_steps``
        (default ``n_steps``; another count integrates the same start again on its own grid).

        ``dq0, dtarget``: ``(n, W)`` (m, rad per unit of each direction); ``B``: ``(n, k)``,
        ``k <= n``, the system torque of each of the ``k`` joint torques that move (none in
        flight), ``dtorque`` ``(k, W)`` their directions (N·m); ``dduration``: ``(W,)`` (s). A
        singular ``A`` (or a flow that is not finite) raises ``ValueError``. This implementation
        is the reference (numpy over :meth:`flow`, the derivative by every torque entry); the
        compiled kernel makes the same in one C++ call, differentiating by the ``k`` torques only."""
        dq0, dtarget = (np.asarray(a, dtype=float) for a in (dq0, dtarget))
        dT = np.asarray(dduration, dtype=float)
        n = len(q0)
        B = np.asarray(B, dtype=float).reshape(n, -1)
        if B.shape[1] > n:
            raise ValueError(f"fixed_point_directions: B must be {n} x k (k <= {n} torque directions)")
        dtau = B @ np.asarray(dtorque, dtype=float).reshape(-1, len(dT))
        K = n_steps if grid_steps is None else int(grid_steps)
        if K < 1:
            raise ValueError("fixed_point_directions: grid_steps must be >= 1")
        f = self.flow(system, q0, v0, tau, duration, n_steps, grid=K == n_steps)
        D = f.D
        rhs = dtarget - D[:n, :n] @ dq0 - D[:n, 2 * n:3 * n] @ dtau - np.outer(f.d_duration[:n], dT)
        with np.errstate(all="ignore"):
            try:
                dv0 = np.linalg.solve(D[:n, n:2 * n], rhs)
            except np.linalg.LinAlgError:
                dv0 = np.full_like(rhs, np.nan)
        if not np.isfinite(dv0).all():
            raise ValueError("fixed_point_directions: A = dq1/dv0 is singular (or the flow not finite): no derivative "
                             "of the fixed point")
        E = np.vstack([dq0, dv0, dtau, dT[None, :] / n_steps])
        dX = D @ E
        q1, v1 = f.q1, f.v1
        if K != n_steps:
            f = self.flow(system, q0, v0, tau, duration, K, grid=True)
            E[-1] = dT / K
        G = f.G @ E  # (K + 1, 2n, W)
        return FixedPointDirections(f.Q, f.V, G[:, :n], G[:, n:], q1, v1, dX[:n], dX[n:], dv0, K)

    @abc.abstractmethod
    def point_velocity_directions(self, system: str, q: np.ndarray, v: np.ndarray, point: np.ndarray,
                                  dq: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """The world ``[vx, vz]`` velocity (m/s) of a body point (``point``: one row ``(joint, x, y,
        z)`` as in :meth:`samples`) at the state ``(q, v)`` of ``system``, differentiated along
        ``W`` directions ``dq, dv`` ``(n, W)`` of the state: ``(2, W)``. Body velocity ``v_l = v +
        w x r`` in the joint's own axes, world velocity ``R v_l``: its derivative by ``v`` is ``R
        (dv_l/dv)``, by ``q`` the same plus ``w_k x (R v_l)`` for the joint's world angular
        Jacobian column ``w_k`` (Pinocchio's ``getJointVelocityDerivatives`` in LOCAL axes).
        :func:`pinospine.phase_derivatives._stance_thesis` (frame velocity derivatives in world
        axes) is the independent derivation it is tested against."""

    @abc.abstractmethod
    def momentum_rate_directions(self, system: str, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dq: np.ndarray,
                                 dv: np.ndarray, dtau: np.ndarray) -> np.ndarray:
        """The rate of the centroidal linear momentum ``[x, z]`` (N; in a stance the ground force
        plus the weight) at ``(q, v)`` of ``system`` under ``tau`` with ABA's accelerations,
        differentiated along ``W`` directions ``dq, dv, dtau`` ``(n, W)``: ``(2, W)``, from
        ``computeABADerivatives`` and ``computeCentroidalDynamicsDerivatives``."""

    @abc.abstractmethod
    def trajectory(self, system: str, q0: np.ndarray, v0: np.ndarray, tau: np.ndarray, duration: float,
                   n_steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """States at every step: ``t`` (k+1,), ``Q`` (k+1, n), ``V`` (k+1, n)."""

    @abc.abstractmethod
    def samples(self, system: str, Q: np.ndarray, V: np.ndarray, tau: np.ndarray, points: np.ndarray,
                force_joint: int = -1) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """World positions and velocities of body points along states, and optionally the
        spatial force through a joint (:meth:`PythonKernel.samples`)."""

    @abc.abstractmethod
    def com_and_points(self, system: str, Q: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centre of mass and world positions of body points at configurations ``Q``."""

    @abc.abstractmethod
    def newton(self, system: str, q0: np.ndarray, target: np.ndarray, duration: float, n_steps: int,
               tau: np.ndarray, v: np.ndarray, tol: float, max_iter: int, max_backtracks: int, probe: bool,
               contraction: float, jacobian0: np.ndarray | None = None) -> tuple:
        """The fixed-point solve of :func:`pinospine.fixed_points.newton`: ``(v, converged,
        residual, iterations, reason_code, q1, v1, shots, jacobian, jacobian_residual, Q, V,
        working_jacobian)`` (``Q, V``: the last shot's grid states, or None)."""

    @abc.abstractmethod
    def jumps(self, system: str, Qt: np.ndarray, Vb: np.ndarray, Va: np.ndarray, foot: np.ndarray, P: np.ndarray,
              JC: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, ...]:
        """Everything a gait reads at ``k`` velocity jumps (thesis ``Qt, Vb, Va``):
        ``(X, H, Vf, E, W)`` (:meth:`pinospine.kernel.compiled.CompiledKernel.jumps`)."""

    @abc.abstractmethod
    def nearest_rows(self, F: np.ndarray, norms: np.ndarray, x: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Indices and squared distances of the (up to) ``k`` rows of ``F`` nearest to ``x``,
        nearest first (``norms``: the rows' squared norms)."""


REASONS = {1: "the phase blew up (non-finite state)", 2: "no convergence in {max_iter} Newton iterations "
           "(residual {norm:.2e})", 3: "singular Jacobian of the end configuration",
           4: "diverging: the velocity correction grew for 3 iterations (residual {norm:.2e})",
           5: "line search found no decrease (residual {norm:.2e})"}


def reason(code: int, norm: float, max_iter: int) -> str:
    """The message of a Newton outcome code (0: converged, "")."""
    return "" if int(code) == 0 else REASONS[int(code)].format(norm=norm, max_iter=max_iter)


__all__ = ["Flow", "Kernel", "REASONS", "Shot", "TABLEAUS", "Tableau", "kernel_choice", "reason", "tableau"]
