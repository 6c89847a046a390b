"""Family ``hotpath``: phases, fixed points and gait evaluation, once per available kernel.

Rows per model and kernel (phase rows once per phase kind, on the reference stride's phases
``3`` flight, ``2`` front stance, ``4`` rear stance):

``shoot_sens`` / ``shoot``
    One ``kernel.shoot`` of the phase at its default step count, with / without the
    sensitivity matrix (the call a Newton iteration makes; the unit the C++ floor is compared on).
``flow``
    One ``kernel.flow`` of the phase at its default step count: the shot with its full
    derivatives ``d[q1; v1]/d[q0, v0, tau, h]`` (issue 17's gradients; compare with
    ``shoot_sens`` and ``shoot``).
``phase_derivatives``
    ``pinospine.phase_derivatives.fixed_point_derivatives`` of the converged fixed point: one
    ``flow``, the implicit-function solve and the map to thesis coordinates.
``simulate_phase``
    One ``ps.simulate_phase`` from the fixed point (default 4 samples per shooting step; in
    stance this includes the ground force at every sample).
``fp_cold``
    ``solve_fixed_point(..., table=False)``: no table, from the straight-line guess.
``fp_warm``
    ``solve_fixed_point(..., table=T)`` with ``T = FixedPointTable(None)`` pre-filled by one
    solve of the same problem (the table's nearest entry is the answer: one shot).
``fp_near``
    ``solve_fixed_point(..., guess=g, table=False)`` where ``g`` is the converged velocity of a
    neighbouring problem (every end angle + 0.01 rad): a warm start that still needs Newton
    iterations, as a table hit during a search usually does.
``fp_near_table``
    The same neighbour, met the way a search meets it: through a table holding only the
    neighbour's entry as its solve left it (velocity and working Jacobian), so the Newton starts
    with chord steps on plain shots.
``gait_fps_cold`` / ``gait_fps_warm``
    The stride's five fixed-point problems (the final ones, after the apex-pitch closure),
    solved one after the other, cold / warm as above.
``evaluate_gait_warm`` / ``evaluate_gait_cold``
    ``ps.evaluate_gait`` at the reference point with a warm in-memory table (pre-filled by one
    evaluation) / with a fresh empty in-memory table every call.
``evaluate_gait_warm_search``
    The warm evaluation as the search makes it (``samples_per_step=1``: the trajectories are
    the converged shots', path constraints checked on the shooting grid).

Columns: median wall time, Runge–Kutta steps (``kernel.calls`` delta / stages), ``kernel.calls``
delta (Pinocchio dynamics calls made by the kernel), every Pinocchio call the row makes
(instrumented), and the share of wall time inside compiled code (:mod:`benchmarks.instrument`).
"""

from __future__ import annotations

import math

import pinospine as ps
from pinospine.fixed_point_table import FixedPointTable
from pinospine.fixed_points import table_features
from pinospine.phase_derivatives import fixed_point_derivatives
from pinospine.phases import engine, n_steps_for

from .common import Row, Settings, errored, measure, skipped
from .instrument import compiled_shares
from .problems import PHASE_ORDER, kernel_calls, kernel_for, use_kernel

GAIT_LABELS = ("1b", "2", "3", "4", "1a")


def _solve(m, p, table):
    return ps.solve_fixed_point(m, p.kind, p.q_start, p.q_end, p.duration, torques=p.torques, table=table)


def workloads(ref):
    """``[(name, phase, fn, long, info_fn)]``: the rows of one model (kernel set by the caller)."""
    m = ref.model
    out = []
    for kind in PHASE_ORDER:
        p = ref.by_kind(kind)

        def shoot_sens(p=p):
            return engine(m).kernel.shoot(p.kind, p.sys_q0, p.sys_v0, p.tau, p.duration, p.n_steps, True)

        def shoot(p=p):
            return engine(m).kernel.shoot(p.kind, p.sys_q0, p.sys_v0, p.tau, p.duration, p.n_steps, False)

        def flow(p=p):
            return engine(m).kernel.flow(p.kind, p.sys_q0, p.sys_v0, p.tau, p.duration, p.n_steps)

        fp_solved = _solve(m, p, False)

        def derivatives(p=p, fp=fp_solved):
            return fixed_point_derivatives(m, fp, p.q_start, p.q_end, p.torques)

        def sim(p=p):
            return ps.simulate_phase(m, p.kind, p.q_start, p.qd0, p.duration, p.torques)

        def cold(p=p):
            return _solve(m, p, False)

        warm_table = FixedPointTable(None)

        def warm(p=p, t=warm_table):
            return _solve(m, p, t)

        def near(p=p):
            return ps.solve_fixed_point(m, p.kind, p.q_start, p.q_end, p.duration, guess=p.near_qd0,
                                        torques=p.torques, table=False)

        near_entry = _near_table_entry(m, p) if p.near_qd0 is not None else None

        def near_table(p=p, e=near_entry):
            t = FixedPointTable(None)  # holds only the neighbour's entry, as its solve left it
            t.add(m.name, p.kind, e[0], e[1], check=False, jacobian=e[2])
            return ps.solve_fixed_point(m, p.kind, p.q_start, p.q_end, p.duration, torques=p.torques, table=t)

        out += [("shoot_sens", kind, shoot_sens, False, None), ("shoot", kind, shoot, False, None),
                ("flow", kind, flow, False, None), ("phase_derivatives", kind, derivatives, False, None),
                ("simulate_phase", kind, sim, False, None), ("fp_cold", kind, cold, False, _fp_info),
                ("fp_warm", kind, warm, False, _fp_info)]
        if p.near_qd0 is not None:
            out.append(("fp_near", kind, near, False, _fp_info))
            if near_entry is not None:
                out.append(("fp_near_table", kind, near_table, False, _fp_info))
    gait_problems = [ref.problems[label] for label in GAIT_LABELS]

    def fps_cold():
        return [_solve(m, p, False) for p in gait_problems]

    gait_table = FixedPointTable(None)

    def fps_warm(t=gait_table):
        return [_solve(m, p, t) for p in gait_problems]

    eval_table = FixedPointTable(None)

    def gait_warm(t=eval_table):
        return ps.evaluate_gait(m, ref.speed, ref.stride_frequency, ref.x, table=t)

    def gait_cold():
        return ps.evaluate_gait(m, ref.speed, ref.stride_frequency, ref.x, table=FixedPointTable(None))

    search_table = FixedPointTable(None)

    def gait_warm_search(t=search_table):
        return ps.evaluate_gait(m, ref.speed, ref.stride_frequency, ref.x, table=t, samples_per_step=1)

    out += [("gait_fps_cold", None, fps_cold, True, _fps_info), ("gait_fps_warm", None, fps_warm, True, _fps_info),
            ("evaluate_gait_warm", None, gait_warm, True, _gait_info),
            ("evaluate_gait_warm_search", None, gait_warm_search, True, _gait_info),
            ("evaluate_gait_cold", None, gait_cold, True, _gait_info)]
    return out


def _near_table_entry(m, p):
    """``(features, qd0, working Jacobian)`` of the neighbouring problem's table entry, as a
    solve of it leaves them (the warm start a search's table gives), or None."""
    t = FixedPointTable(None)
    fp = ps.solve_fixed_point(m, p.kind, p.near.q_start, p.near.q_end, p.duration, torques=p.torques, table=t)
    if not fp.converged:
        return None
    feats = table_features(p.kind, p.near.q_start, p.near.q_end, p.duration,
                           engine(m).system_torque(p.kind, p.torques), n_steps_for(p.duration, None, p.kind))
    hits = t.nearest_with_jacobians(m.name, p.kind, feats, m.n, 1)
    return (feats, hits[0][1], hits[0][2]) if hits and hits[0][0] < 1e-24 else None


def _fp_info(fp) -> dict:
    return {"converged": bool(fp.converged), "residual": float(fp.residual), "iterations": int(fp.iterations),
            "shots": int(fp.shots), "source": fp.source}


def _fps_info(fps) -> dict:
    return {"converged": all(f.converged for f in fps), "residual": max(float(f.residual) for f in fps),
            "iterations": sum(int(f.iterations) for f in fps), "shots": sum(int(f.shots) for f in fps),
            "source": ",".join(f.source for f in fps)}


def _gait_info(g) -> dict:
    fps = [p.fixed_point for p in g.phases.values() if p.fixed_point is not None]
    info = _fps_info(fps) if fps else {}
    info.update({"complete": bool(g.complete), "feasible": bool(g.feasible),
                 "cost_of_transport": float(g.cost_of_transport)})
    return info


def run(refs, kernels: dict, settings: Settings, log=print) -> tuple[list[Row], dict]:
    """Rows of the ``hotpath`` family.

    Parameters
    ----------
    refs : list of Reference
    kernels : dict
        ``{model name: (available kernel names, {unavailable name: reason})}``.

    Returns
    -------
    rows : list of Row
    ours : dict
        ``{(model, name, phase, kernel): median seconds}`` for the other families' ratios.
    """
    rows: list[Row] = []
    ours: dict = {}
    for ref in refs:
        m = ref.model
        names, why = kernels[m.name]
        for kname, reason in why.items():
            rows.append(skipped("hotpath", "all", f"kernel {kname!r} unavailable ({reason})", model=m.name,
                                kernel=kname))
        stages = engine(m).method.stages
        for kname in names:
            kernel = kernel_for(m, kname)
            for name, phase, fn, long, info_fn in workloads(ref):
                try:
                    with use_kernel(m, kernel):
                        c0 = kernel_calls(m)
                        result = fn()  # also fills a warm table on its first call
                        dcalls = kernel_calls(m) - c0
                        if name in ("fp_warm", "gait_fps_warm", "evaluate_gait_warm", "evaluate_gait_warm_search"):
                            c0 = kernel_calls(m)
                            result = fn()
                            dcalls = kernel_calls(m) - c0
                        reps = settings.long_repeats if long else settings.repeats
                        t = measure(fn, reps, 0.0 if long else settings.sample_time, warmup=0)
                    shares = compiled_shares(fn, m, kernel, t.median, 3 if long else 5, settings.sample_time)
                except Exception as exc:
                    rows.append(errored("hotpath", name, exc, model=m.name, phase=phase, kernel=kname))
                    continue
                extra = {"steps": dcalls / stages if stages else None, "kernel_calls": dcalls, "timing": t.to_dict()}
                if info_fn is not None:
                    extra.update(info_fn(result))
                if name == "simulate_phase":
                    extra["steps"] = int(result.steps)
                extra.update(shares)
                notes = ""
                if "converged" in extra and not extra["converged"]:
                    notes = "NOT converged"
                rows.append(Row("hotpath", name, model=m.name, phase=phase, kernel=kname, seconds=t.median,
                                notes=notes, extra=extra))
                ours[(m.name, name, phase, kname)] = t.median
                ic = shares.get("in_compiled")
                log(f"  hotpath {m.name:11s} {kname:8s} {name:18s} {phase or '':12s} {t.median * 1e3:9.3f} ms  "
                    f"steps {extra['steps'] if extra['steps'] is not None else '-'}  in_C "
                    f"{'-' if ic is None or not math.isfinite(ic) else f'{100 * ic:.0f}%'}")
    return rows, ours
