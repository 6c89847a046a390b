"""The cost of the exact derivatives against the shots they extend, in one process.

``python -m benchmarks.derivatives [--rounds N]``: at each reference stride's flight, front and
rear stance (the ``hotpath`` family's problems, both built-in models, the kernel in use), times in
turn a plain ``kernel.shoot``, a shoot with the initial-velocity sensitivities the Newton solves
use, ``kernel.flow`` (the full derivative ``d[q1; v1]/d[q0, v0, tau, h]``) and
``fixed_point_derivatives`` of the converged fixed point, 20 calls each, ``N`` rounds; each ratio
(to the plain shoot) is the median over rounds of the ratios within a round, so a shared
machine's load cancels as far as it can. Then, per model, a warm ``evaluate_gait`` with and
without ``gradients=True`` (the whole stride's exact gradients), alternating, and where the
gradients' time goes (``stride_gradients`` against the five compiled phase calls it needs,
``kernel.fixed_point_directions``).
"""

from __future__ import annotations

import argparse
import statistics
import time

import pinospine as ps
from pinospine.phase_derivatives import fixed_point_derivatives
from pinospine.phases import engine

from .problems import reference


def rows(rounds: int = 15, calls: int = 20) -> list[dict]:
    """One row per model and phase kind: steps, the plain shoot's median time (s) and the ratios."""
    out = []
    for name in ("rigid", "articulated"):
        ref = reference(name)
        m = ref.model
        k = engine(m).kernel
        for kind in ("flight", "front_stance", "rear_stance"):
            p = ref.by_kind(kind)
            fp = ps.solve_fixed_point(m, p.kind, p.q_start, p.q_end, p.duration, torques=p.torques, table=False)
            args = (p.kind, p.sys_q0, p.sys_v0, p.tau, p.duration, p.n_steps)
            fns = {"shoot": lambda a=args, k=k: k.shoot(*a, False),
                   "shoot_sens": lambda a=args, k=k: k.shoot(*a, True),
                   "flow": lambda a=args, k=k: k.flow(*a),
                   "fixed_point_derivatives": lambda p=p, fp=fp, m=m: fixed_point_derivatives(
                       m, fp, p.q_start, p.q_end, p.torques)}
            ratios = {n: [] for n in fns}
            base = []
            for _ in range(rounds):
                t = {}
                for n, f in fns.items():
                    t0 = time.perf_counter()
                    for _ in range(calls):
                        f()
                    t[n] = (time.perf_counter() - t0) / calls
                base.append(t["shoot"])
                for n in fns:
                    ratios[n].append(t[n] / t["shoot"])
            out.append({"model": name, "phase": kind, "kernel": k.name, "steps": p.n_steps,
                        "shoot_s": statistics.median(base),
                        **{f"{n}/shoot": statistics.median(v) for n, v in ratios.items() if n != "shoot"}})
    return out


def gait_rows(rounds: int = 7) -> list[dict]:
    """Per built-in model: a warm ``evaluate_gait`` at the reference stride (the search's setting,
    one sample per step, a table pre-filled by one evaluation) with and without
    ``gradients=True``, alternating; median times (s) and their ratio."""
    from pinospine.fixed_point_table import FixedPointTable

    out = []
    for name in ("rigid", "articulated"):
        ref = reference(name)
        table = FixedPointTable(None)
        args = (ref.model, ref.speed, ref.stride_frequency, ref.x)
        ps.evaluate_gait(*args, table=table, samples_per_step=1)
        plain, grad = [], []
        for _ in range(rounds):
            for flag, acc in ((False, plain), (True, grad)):
                t0 = time.perf_counter()
                for _ in range(5):
                    ps.evaluate_gait(*args, table=table, samples_per_step=1, gradients=flag)
                acc.append((time.perf_counter() - t0) / 5)
        out.append({"model": name, "plain_s": statistics.median(plain), "gradients_s": statistics.median(grad),
                    "ratio": statistics.median(g / p for g, p in zip(grad, plain, strict=True))})
    return out


def gradient_parts(rounds: int = 9) -> list[dict]:
    """Per built-in model, where a warm ``evaluate_gait(gradients=True)`` spends its time beyond
    the plain evaluation, alternating in one process (thread CPU time, so a shared machine's
    other processes count less): the plain evaluation, ``stride_gradients`` of the evaluated
    stride, and its five calls of ``kernel.fixed_point_directions`` alone (the compiled flows
    the gradients cannot do without: replayed with the arguments ``stride_gradients`` passed,
    recorded once); medians (s) and the ratios to the plain evaluation."""
    from pinospine.fixed_point_table import FixedPointTable
    from pinospine.stride_gradients import stride_gradients

    out = []
    for name in ("rigid", "articulated"):
        ref = reference(name)
        m, table = ref.model, FixedPointTable(None)
        args = (m, ref.speed, ref.stride_frequency, ref.x)
        g = ps.evaluate_gait(*args, table=table, samples_per_step=1)
        kern = engine(m).kernel
        calls = []
        record = kern.fixed_point_directions

        def recording(*a, record=record, calls=calls, **k):
            calls.append((a, k))
            return record(*a, **k)

        kern.fixed_point_directions = recording  # an instance attribute, removed below
        try:
            stride_gradients(m, g)
        finally:
            del kern.fixed_point_directions

        def flows(calls=calls, kern=kern):
            for a, k in calls:
                kern.fixed_point_directions(*a, **k)

        fns = {"plain": lambda args=args, table=table: ps.evaluate_gait(*args, table=table, samples_per_step=1),
               "stride_gradients": lambda m=m, g=g: stride_gradients(m, g), "flows": flows}
        t = {k: [] for k in fns}
        for _ in range(rounds):
            for k, f in fns.items():
                t0 = time.thread_time()
                for _ in range(5):
                    f()
                t[k].append((time.thread_time() - t0) / 5)
        med = {k: statistics.median(v) for k, v in t.items()}
        out.append({"model": name, **{f"{k}_s": v for k, v in med.items()},
                    "gradients/plain": 1.0 + med["stride_gradients"] / med["plain"],
                    "flows/plain": med["flows"] / med["plain"],
                    "rest/plain": (med["stride_gradients"] - med["flows"]) / med["plain"]})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.derivatives", description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=15, help="alternating rounds (default: %(default)s)")
    args = ap.parse_args(argv)
    print("| model | phase | kernel | steps | plain shoot | shoot with v0 sensitivities | flow | "
          "fixed_point_derivatives |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows(args.rounds):
        print(f"| {r['model']} | {r['phase']} | {r['kernel']} | {r['steps']} | {1e6 * r['shoot_s']:.0f} µs | "
              f"{r['shoot_sens/shoot']:.2f}× | {r['flow/shoot']:.2f}× | {r['fixed_point_derivatives/shoot']:.2f}× |")
    print()
    print("| model | warm evaluate_gait | with gradients=True | ratio |")
    print("| --- | --- | --- | --- |")
    for r in gait_rows():
        print(f"| {r['model']} | {1e3 * r['plain_s']:.2f} ms | {1e3 * r['gradients_s']:.2f} ms | {r['ratio']:.1f}× |")
    print()
    print("| model | plain evaluation (thread CPU) | stride_gradients | of which the five fixed_point_directions | "
          "(plain + stride_gradients) / plain | flows / plain | the rest / plain |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for r in gradient_parts():
        print(f"| {r['model']} | {1e3 * r['plain_s']:.2f} ms | {1e3 * r['stride_gradients_s']:.2f} ms | "
              f"{1e3 * r['flows_s']:.2f} ms | {r['gradients/plain']:.2f}× | {r['flows/plain']:.2f}× | "
              f"{r['rest/plain']:.2f}× |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
