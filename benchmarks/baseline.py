"""Family ``baseline``: the thesis-style reference a user would otherwise write.

The same problems solved the obvious way:

* dynamics through the model API in full (thesis) coordinates — ``m.flight_acceleration`` in
  flight; in stance the KKT pinned-foot dynamics of ``m.stance_acceleration`` (computeFrameJacobian
  + forwardKinematics + getFrameClassicalAcceleration + ``forwardDynamics`` with the 2-row foot
  Jacobian). ``stance_acceleration`` itself cannot be handed to ``solve_ivp``: it rejects any
  state whose stance-foot velocity exceeds 1e-6 m/s, and ``solve_ivp``'s first-step probe
  ``y0 + h0 f(y0)`` (and later Runge–Kutta stages) leave the constraint manifold by ~1e-5 m/s,
  so the baseline calls the same four Pinocchio functions without that check (slightly
  *cheaper* than the API call);
* SciPy ``solve_ivp`` RK45 at ``rtol = atol = 1e-10`` (end configuration within
  2e-12–2.3e-11 of DOP853 at 1e-13 on the six reference phases; at 1e-9 up to 1.9e-10, above
  the 1e-10 target);
* Newton on the end-configuration error with a forward-difference Jacobian (step
  ``sqrt(eps) * max(1, |u_j|)``, one extra integration per unknown), full steps, stopping at a
  residual of 1e-10 (the same test as ``solve_fixed_point``) or after 30 iterations. Unknowns:
  all n velocities in flight; in stance the n - 2 angle rates, the base rates following from
  the pinned foot (``J_base qd_base = -J_angles qd_angles``), conditions on the n - 2 angles;
* cold: from the same straight-line guess as ``solve_fixed_point``; warm: from its own
  converged velocity of the same problem (as our warm row starts from the table's entry);
  near: from its own converged velocity of the neighbouring problem (every end angle
  + 0.01 rad), as our ``fp_near`` row starts from ours.

Each row reports the baseline's median time, the residual it reached, its iterations and
right-hand-side evaluations, ``|qd0 - ours|``, and ``ratio`` = baseline time / our time for
the same work (per kernel).
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

from pinospine.models import GRAVITY
from pinospine.phases import FOOT_OF

from .common import Row, Settings, errored

RTOL = 1e-10
ATOL = 1e-10
TOL = 1e-10
MAX_ITER = 30
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_XZ = [0, 2]
_FD = float(np.sqrt(np.finfo(float).eps))


def thesis_rhs(m, kind: str, torques: dict):
    """``f(t, y)`` of the full-coordinate state ``y = [q, qd]`` (thesis coordinates)."""
    n = m.n
    foot = FOOT_OF[kind]
    if foot is None:
        def f(t, y):
            return np.concatenate([y[n:], m.flight_acceleration(y[:n], y[n:], torques)])
        return f
    P, Pinv = m.cmap.P, m.cmap.P_inv
    md, dd = m.pin_model, m.pin_data
    fid = m.foot_frame[foot]
    tau = m.cmap.pin_torque(torques)
    zero = np.zeros(n)

    def f(t, y):  # m.stance_acceleration without its pinned-foot velocity check
        qp, vp = P @ y[:n], P @ y[n:]
        J = pin.computeFrameJacobian(md, dd, qp, fid, _LWA)[_XZ]
        pin.forwardKinematics(md, dd, qp, vp, zero)
        gamma = pin.getFrameClassicalAcceleration(md, dd, fid, _LWA).linear[_XZ]
        a = pin.forwardDynamics(md, dd, qp, vp, tau, J, gamma, 0.0)
        return np.concatenate([y[n:], Pinv @ a])
    return f


class ThesisFixedPoint:
    """The baseline fixed-point solver for one phase problem (see the module docstring)."""

    def __init__(self, m, problem, rtol: float = RTOL, atol: float = ATOL):
        self.m = m
        self.p = problem
        self.rtol, self.atol = rtol, atol
        self.f = thesis_rhs(m, problem.kind, problem.torques)
        self.foot = FOOT_OF[problem.kind]
        n = m.n
        self.rows = slice(0, n) if self.foot is None else slice(2, n)
        if self.foot is not None:
            J = m.foot_jacobian(problem.q_start, self.foot)
            self._base = -np.linalg.solve(J[:, :2], J[:, 2:])
        self.nfev = 0

    def qd0(self, u: np.ndarray) -> np.ndarray:
        if self.foot is None:
            return u
        return np.concatenate([self._base @ u, u])

    def straight_guess(self) -> np.ndarray:
        p = self.p
        if self.foot is None:
            u = (p.q_end - p.q_start) / p.duration
            u[1] += 0.5 * GRAVITY * p.duration
            return u
        return (p.q_end[2:] - p.q_start[2:]) / p.duration

    def residual(self, u: np.ndarray) -> np.ndarray:
        p = self.p
        sol = solve_ivp(self.f, (0.0, p.duration), np.concatenate([p.q_start, self.qd0(u)]), method="RK45",
                        rtol=self.rtol, atol=self.atol)
        self.nfev += sol.nfev
        return sol.y[: self.m.n, -1][self.rows] - p.q_end[self.rows]

    def solve(self, u0: np.ndarray) -> dict:
        self.nfev = 0
        u = np.array(u0, dtype=float)
        r = self.residual(u)
        it = 0
        while True:
            res = float(np.max(np.abs(r)))
            if not np.isfinite(res) or res <= TOL or it >= MAX_ITER:
                break
            Jf = np.empty((len(r), len(u)))
            for j in range(len(u)):
                h = _FD * max(1.0, abs(u[j]))
                e = u.copy()
                e[j] += h
                Jf[:, j] = (self.residual(e) - r) / h
            u = u + np.linalg.solve(Jf, -r)
            r = self.residual(u)
            it += 1
        return {"u": u, "qd0": self.qd0(u), "residual": res, "iterations": it, "nfev": self.nfev,
                "converged": bool(res <= TOL)}

    def simulate(self, n_samples: int) -> int:
        """The baseline of ``simulate_phase``: one dense ``solve_ivp`` from our fixed point."""
        p = self.p
        sol = solve_ivp(self.f, (0.0, p.duration), np.concatenate([p.q_start, p.qd0]), method="RK45",
                        rtol=self.rtol, atol=self.atol, t_eval=np.linspace(0.0, p.duration, n_samples))
        return sol.nfev


def _timed(fn, repeats: int):
    times, out = [], None
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def run(refs, ours: dict, kernel_names: dict, settings: Settings, log=print) -> list[Row]:
    """Rows of the ``baseline`` family: one per (problem, our kernel).

    ``ours`` maps ``(model, row name, phase, kernel)`` to our median (from the hotpath family).
    """
    from .hotpath import GAIT_LABELS
    from .problems import PHASE_ORDER

    rows: list[Row] = []
    for ref in refs:
        m = ref.model
        reps = settings.baseline_repeats
        measured = []  # (name, phase, seconds, info)
        solvers = {label: ThesisFixedPoint(m, p) for label, p in ref.problems.items()}
        cold, warm = {}, {}
        try:
            for label in GAIT_LABELS:
                s = solvers[label]
                t, info = _timed(lambda s=s: s.solve(s.straight_guess()), reps)
                cold[label] = (t, info)
                tw, infow = _timed(lambda s=s, u=info["u"]: s.solve(u), reps)
                warm[label] = (tw, infow)
        except Exception as exc:
            rows.append(errored("baseline", "fixed points", exc, model=m.name))
            continue
        for kind in PHASE_ORDER:
            label = ref.by_kind(kind).label
            s = solvers[label]
            p = ref.problems[label]
            n_samples = 4 * p.n_steps + 1  # simulate_phase's default output grid
            ts, nfev = _timed(lambda s=s, k=n_samples: s.simulate(k), reps)
            measured.append(("simulate_phase", kind, ts, {"nfev": nfev, "residual": None}))
            measured.append(("fp_cold", kind, cold[label][0], cold[label][1]))
            measured.append(("fp_warm", kind, warm[label][0], warm[label][1]))
            if p.near is not None:
                try:
                    sn = ThesisFixedPoint(m, p.near)
                    u_near = sn.solve(sn.straight_guess())["u"]
                    tn, infon = _timed(lambda s=s, u=u_near: s.solve(u), reps)
                    measured.append(("fp_near", kind, tn, infon))
                    # our table-started row has the same start information (the neighbour's
                    # solution; ours also keeps the neighbour's Jacobian): the same baseline
                    measured.append(("fp_near_table", kind, tn, infon))
                except Exception as exc:
                    rows.append(errored("baseline", "fp_near", exc, model=m.name, phase=kind))
        for name, src in (("gait_fps_cold", cold), ("gait_fps_warm", warm)):
            infos = [src[label][1] for label in GAIT_LABELS]
            measured.append((name, None, sum(src[label][0] for label in GAIT_LABELS),
                             {"residual": max(i["residual"] for i in infos),
                              "iterations": sum(i["iterations"] for i in infos),
                              "nfev": sum(i["nfev"] for i in infos),
                              "converged": all(i["converged"] for i in infos),
                              "dqd0": max(float(np.max(np.abs(i["qd0"] - ref.problems[label].qd0)))
                                          for i, label in zip(infos, GAIT_LABELS, strict=True))}))
        for name, phase, t, info in measured:
            extra = {k: v for k, v in info.items() if k not in ("u", "qd0")}
            if "qd0" in info:
                label = ref.by_kind(phase).label
                extra["dqd0"] = float(np.max(np.abs(info["qd0"] - ref.problems[label].qd0)))
            extra.update({"rtol": RTOL, "atol": ATOL, "baseline_s": t})
            notes = "solve_ivp RK45 + forward-difference Newton" if name != "simulate_phase" else \
                "solve_ivp RK45, dense output on simulate_phase's grid (no ground forces)"
            if info.get("converged") is False:
                notes += f"; residual reached {info['residual']:.1e} > 1e-10"
            for kname in kernel_names[m.name]:
                our = ours.get((m.name, name, phase, kname))
                ratio = t / our if our else None
                rows.append(Row("baseline", name, model=m.name, phase=phase, kernel=kname, seconds=t, ratio=ratio,
                                ratio_desc="baseline / ours", notes=notes, extra={**extra, "ours_s": our}))
            log(f"  baseline {m.name:11s} {name:15s} {phase or '':12s} {t * 1e3:9.1f} ms  "
                f"residual {info['residual'] if info['residual'] is not None else float('nan'):.1e}")
    return rows
