"""The compiled phase kernel (``pinospine._kernel``, C++ over libpinocchio) behind the same
interface (:class:`pinospine.kernel.base.Kernel`) as :class:`pinospine.kernel.python.PythonKernel`.

Each Pinocchio system is rebuilt in C++ from its exported spec
(:func:`pinospine.kernel.spec.model_spec`) — a Boost.Python ``pin.Model`` cannot cross into a
nanobind module — and integrated with the same fixed-step Runge–Kutta tableau and the same
exact discrete sensitivities; the two kernels agree to ~1e-12 (``tests/test_kernel_*.py``).
Importing this module raises ImportError when the extension was not built (the caller then
falls back to the pure-Python kernel with one warning).
"""

from __future__ import annotations

import numpy as np

from . import _loader
from .base import FixedPointDirections, Flow, Kernel, Shot, Tableau
from .spec import model_spec

_MODULE = _loader.load()
if _MODULE is None:
    raise ImportError(f"pinospine._kernel unavailable: {_loader.reason()}")


class CompiledKernel(Kernel):
    """Kernel with the interface of :class:`~pinospine.kernel.PythonKernel`, in C++.

    Parameters
    ----------
    systems : dict
        ``{name: pinocchio.Model}`` (1-DoF joints, nq == nv).
    method : Tableau
    """

    name = "compiled"

    def __init__(self, systems: dict, method: Tableau):
        self.method = method
        self.systems = {}
        self._joint_index = {}  # the Python model's joint indices -> the rebuilt model's (composites expand)
        for key, model in systems.items():
            system = _MODULE.System(model_spec(model), np.ascontiguousarray(method.A, dtype=float),
                                    np.ascontiguousarray(method.b, dtype=float),
                                    np.ascontiguousarray(method.c, dtype=float))
            self.systems[key] = system
            names = list(system.model_info()["names"])
            self._joint_index[key] = np.array([names.index(nm) for nm in model.names], dtype=float)
        self.calls = 0

    def shoot(self, system: str, q0: np.ndarray, v0: np.ndarray, tau: np.ndarray, duration: float,
              n_steps: int, sensitivities: bool = True) -> Shot:
        """Integrate ``system`` from ``(q0, v0)`` for ``duration`` s in ``n_steps`` equal steps."""
        q1, v1, dq, dv = self.systems[system].shoot(q0, v0, tau, float(duration), int(n_steps), bool(sensitivities))
        self.calls += n_steps * self.method.stages
        return Shot(q1, v1, dq, dv)

    def flow(self, system: str, q0: np.ndarray, v0: np.ndarray, tau: np.ndarray, duration: float,
             n_steps: int, grid: bool = False) -> Flow:
        """:meth:`pinospine.kernel.PythonKernel.flow` in one C++ call."""
        q1, v1, D, Q, V, G = self.systems[system].flow(q0, v0, tau, float(duration), int(n_steps), bool(grid))
        self.calls += n_steps * self.method.stages
        if G is not None:
            G = G.reshape(len(G), D.shape[0], D.shape[1])
        return Flow(q1, v1, D, int(n_steps), Q, V, G)

    def fixed_point_directions(self, system: str, q0: np.ndarray, v0: np.ndarray, tau: np.ndarray, duration: float,
                               n_steps: int, dq0: np.ndarray, dtarget: np.ndarray, B: np.ndarray,
                               dtorque: np.ndarray, dduration: np.ndarray,
                               grid_steps: int | None = None) -> FixedPointDirections:
        """:meth:`pinospine.kernel.base.Kernel.fixed_point_directions` in one C++ call."""
        K = int(n_steps if grid_steps is None else grid_steps)
        dT = np.asarray(dduration, dtype=float)
        n, W = len(q0), len(dT)
        Q, V, dQ, dV, q1, v1, dq1, dv1, dv0 = self.systems[system].fixed_point_directions(
            q0, v0, tau, float(duration), int(n_steps), np.asarray(dq0, dtype=float), np.asarray(dtarget, dtype=float),
            np.asarray(B, dtype=float).reshape(n, -1), np.asarray(dtorque, dtype=float).reshape(-1, W), dT, K)
        self.calls += (n_steps + (K if K != n_steps else 0)) * self.method.stages
        return FixedPointDirections(Q, V, dQ.reshape(K + 1, n, W), dV.reshape(K + 1, n, W), q1, v1, dq1, dv1, dv0, K)

    def newton(self, system: str, q0: np.ndarray, target: np.ndarray, duration: float, n_steps: int,
               tau: np.ndarray, v: np.ndarray, tol: float, max_iter: int, max_backtracks: int, probe: bool,
               contraction: float, jacobian0: np.ndarray | None = None):
        """The whole fixed-point solve of :func:`pinospine.fixed_points.newton` in one C++ call.

        Returns ``(v, converged, residual, iterations, reason_code, q1, v1, shots, jacobian,
        jacobian_residual, Q, V, working_jacobian)``."""
        out = self.systems[system].newton(q0, target, tau, float(duration), int(n_steps), v, float(tol),
                                          int(max_iter), int(max_backtracks), bool(probe), float(contraction),
                                          jacobian0)
        self.calls += out[7] * n_steps * self.method.stages
        return out

    def momentum_rate_directions(self, system: str, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dq: np.ndarray,
                                 dv: np.ndarray, dtau: np.ndarray) -> np.ndarray:
        """:meth:`pinospine.kernel.base.Kernel.momentum_rate_directions` in one C++ call."""
        return self.systems[system].momentum_rate_directions(q, v, tau, np.asarray(dq, dtype=float),
                                                             np.asarray(dv, dtype=float), np.asarray(dtau, dtype=float))

    def point_velocity_directions(self, system: str, q: np.ndarray, v: np.ndarray, point: np.ndarray,
                                  dq: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """:meth:`pinospine.kernel.base.Kernel.point_velocity_directions` in one C++ call (the joint
        index is the Python model's)."""
        pt = np.array(point, dtype=float).reshape(1, 4)
        pt[0, 0] = self._joint_index[system][int(pt[0, 0])]
        return self.systems[system].point_velocity_directions(q, v, pt, np.asarray(dq, dtype=float),
                                                              np.asarray(dv, dtype=float))

    def samples(self, system: str, Q: np.ndarray, V: np.ndarray, tau: np.ndarray, points: np.ndarray,
                force_joint: int = -1) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """:meth:`pinospine.kernel.PythonKernel.samples` in one C++ call (joint indices are the
        Python model's; a composite joint's body hangs from its last sub-joint in C++)."""
        index = self._joint_index[system]
        pts = np.array(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 4:
            raise ValueError(f"points must be (p, 4) rows (joint, x, y, z), got shape {pts.shape}")
        pts[:, 0] = index[pts[:, 0].astype(int)]
        fj = int(index[force_joint]) if force_joint > 0 else -1
        return self.systems[system].samples(np.ascontiguousarray(Q, dtype=float), np.ascontiguousarray(V, dtype=float),
                                            np.asarray(tau, dtype=float), pts, fj)

    def trajectory(self, system: str, q0: np.ndarray, v0: np.ndarray, tau: np.ndarray, duration: float,
                   n_steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """States at every step: ``t`` (k+1,), ``Q`` (k+1, n), ``V`` (k+1, n)."""
        t, Q, V = self.systems[system].trajectory(q0, v0, tau, float(duration), int(n_steps))
        self.calls += n_steps * self.method.stages
        return t, Q, V

    def com_and_points(self, system: str, Q: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`pinospine.kernel.PythonKernel.com_and_points` in one C++ call (joint indices are
        the Python model's)."""
        index = self._joint_index[system]
        pts = np.array(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 4:
            raise ValueError(f"points must be (p, 4) rows (joint, x, y, z), got shape {pts.shape}")
        pts[:, 0] = index[pts[:, 0].astype(int)]
        return self.systems[system].com_and_points(np.ascontiguousarray(Q, dtype=float), pts)

    def jumps(self, system: str, Qt: np.ndarray, Vb: np.ndarray, Va: np.ndarray, foot: np.ndarray, P: np.ndarray,
              JC: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, ...]:
        """Everything a gait reads at ``k`` velocity jumps of ``system`` in one C++ call (row by
        row what :meth:`pinospine.models.QuadrupedModel._jump` computes): ``Qt, Vb, Va`` (k, n)
        thesis configuration and velocities before / after, ``foot`` (k,) the stance foot's row
        of ``points`` ((joint, x, y, z), the Python model's joint indices) or -1 at mid-flight,
        ``P`` (n, n) thesis -> system coordinates, ``JC`` (n, n - 3) the joint impulses'
        generalized forces. Returns ``(X, H, Vf, E, W)``: impulses (k, n), mid-flight momentum
        change (k, 3), stance-foot velocity before / after (k, 4), kinetic energy before / after
        (k, 2), work of each impulse (k, n)."""
        index = self._joint_index[system]
        pts = np.array(points, dtype=float)
        pts[:, 0] = index[pts[:, 0].astype(int)]
        return self.systems[system].jumps(np.ascontiguousarray(Qt, dtype=float), np.ascontiguousarray(Vb, dtype=float),
                                          np.ascontiguousarray(Va, dtype=float), np.asarray(foot, dtype=np.int64),
                                          P, JC, pts)

    def nearest_rows(self, F: np.ndarray, norms: np.ndarray, x: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The table lookup's ranking in one C++ call (the same ranking as the numpy reference)."""
        return _MODULE.nearest_rows(F, norms, np.ascontiguousarray(x, dtype=float), k)


def nearest_rows(F: np.ndarray, norms: np.ndarray, x: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`CompiledKernel.nearest_rows` without a kernel instance."""
    return _MODULE.nearest_rows(F, norms, np.ascontiguousarray(x, dtype=float), k)


# ------------------------------------------------------------------ debug (benchmarks and tools only)
def debug_system(spec: dict, method: Tableau):
    """For benchmarks and tools only: the bare extension ``System`` of a model spec (no wrapper, no call counting)."""
    return _MODULE.System(spec, np.ascontiguousarray(method.A, dtype=float),
                          np.ascontiguousarray(method.b, dtype=float), np.ascontiguousarray(method.c, dtype=float))
