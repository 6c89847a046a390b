"""The readable table printed at the end of a run."""

from __future__ import annotations

import math

from . import FAMILIES
from .common import Row, Settings, unit_of


def _t(seconds) -> str:
    if seconds is None or not isinstance(seconds, int | float) or not math.isfinite(seconds):
        return "-"
    v, u = unit_of(seconds)
    u = "µs" if u == "us" else u
    return f"{v:.3g} {u}" if v < 100 else f"{v:.0f} {u}"


def _pct(x) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{100 * x:.0f}%"


def _x(x) -> str:
    return "-" if x is None or not math.isfinite(x) else (f"{x:.1f}x" if x < 100 else f"{x:.0f}x")


def _e(x) -> str:
    return "-" if x is None or not isinstance(x, int | float) or not math.isfinite(x) else f"{x:.1e}"


def _table(headers, body) -> str:
    widths = [max(len(str(h)), *(len(str(r[i])) for r in body)) if body else len(str(h))
              for i, h in enumerate(headers)]
    line = "  ".join(str(h).ljust(w) for h, w in zip(headers, widths, strict=True))
    out = [line, "  ".join("-" * w for w in widths)]
    for r in body:
        out.append("  ".join(str(c).ljust(w) for c, w in zip(r, widths, strict=True)))
    return "\n".join(out)


def _others(rows: list[Row]) -> list[str]:
    return [f"  {r.family}/{r.name}"
            + "".join(f" {x}" for x in (r.model, r.phase, r.kernel) if x)
            + f": {r.notes}" for r in rows if r.status != "ok"]


def print_report(rows: list[Row], machine: dict, settings: Settings) -> None:
    fam = {}
    for r in rows:
        fam.setdefault(r.family, []).append(r)

    api = [r for r in fam.get("api", []) if r.status == "ok"]
    if fam.get("api"):
        print("\n== 1. Model API calls vs the raw Pinocchio calls inside them (median per call)")
        body = [(r.model, r.name + (f"[{r.phase}]" if r.phase else ""), _t(r.seconds), _t(r.extra["raw_s"]),
                 _t(r.extra["core_s"]), _x(r.ratio), _t(r.extra.get("mapped_s")), _x(r.extra.get("ratio_mapped")),
                 r.notes.removeprefix("raw = ")[:70]) for r in api]
        print(_table(("model", "call", "API", "raw", "core", "API/raw", "mapped", "API/mapped",
                      "raw = Pinocchio calls inside"), body))
        print("\n".join(_others(fam["api"])))

    hot = [r for r in fam.get("hotpath", []) if r.status == "ok"]
    if fam.get("hotpath"):
        print("\n== 2. Hot path per phase kind, model and kernel (median wall time)")
        body = []
        for r in hot:
            e = r.extra
            conv = ""
            if "iterations" in e:
                conv = f"{e['iterations']} it / {e['shots']} sh, res {_e(e.get('residual'))}"
                if not e.get("converged", True):
                    conv += " NOT CONVERGED"
            steps = e.get("steps")
            entry = e.get("kernel_entry_calls") or {}
            shots = "/".join(f"{entry.get(k, 0):.0f}" for k in ("shoot", "trajectory"))
            pcalls = e.get("pinocchio_calls_all")
            body.append((r.model, r.kernel, r.name, r.phase or "-", _t(r.seconds),
                         "-" if steps is None else f"{steps:.0f}", e.get("kernel_calls", "-"),
                         "-" if pcalls is None else f"{pcalls:.0f}", shots, _pct(e.get("in_compiled")),
                         _pct(e.get("numpy_c_visible")), conv))
        print(_table(("model", "kernel", "row", "phase", "wall", "RK steps", "kernel.calls", "pin calls",
                      "shoot/traj", "in_C", "np_C>=", "fixed points (final)"), body))
        print("  kernel.calls: the kernel's Pinocchio dynamics calls (ABA / ABA derivatives); pin calls: every "
              "Pinocchio call of the row;\n  shoot/traj: kernel.shoot / kernel.trajectory calls; in_C: share of "
              "wall time inside Pinocchio calls (and a compiled kernel's\n  entry points), timed by wrappers; "
              "np_C>=: cProfile-visible numpy C functions (operators are invisible: a lower bound);\n  see "
              "benchmarks/instrument.py and the py-spy table (6.) for the full split")
        print("\n".join(_others(fam["hotpath"])))

    base = [r for r in fam.get("baseline", []) if r.status == "ok"]
    if fam.get("baseline"):
        print("\n== 3. Thesis-style baseline (solve_ivp RK45 rtol=atol=1e-10 + forward-difference Newton) vs ours")
        body = [(r.model, r.name, r.phase or "-", r.kernel, _t(r.seconds), _t(r.extra.get("ours_s")), _x(r.ratio),
                 _e(r.extra.get("residual")), r.extra.get("iterations", "-"), r.extra.get("nfev", "-"),
                 _e(r.extra.get("dqd0"))) for r in base]
        print(_table(("model", "row", "phase", "kernel", "baseline", "ours", "speedup", "residual", "Newton it",
                      "rhs evals", "|dqd0| vs ours"), body))
        print("\n".join(_others(fam["baseline"])))

    if fam.get("floor"):
        print("\n== 4. C++ floor (ours / floor for the same shot)")
        ok = [r for r in fam["floor"] if r.status == "ok"]
        if ok:
            body = [(r.model, r.name, r.phase, r.kernel, _t(r.seconds), _t(r.extra.get("ours_s")), _x(r.ratio),
                     _e(r.extra.get("max_dq1"))) for r in ok]
            print(_table(("model", "row", "phase", "kernel", "floor", "ours", "ours/floor", "max |dq1|"), body))
        print("\n".join(_others(fam["floor"])))

    if fam.get("search"):
        print("\n== 5a. One search point (search_gait)")
        ok = [r for r in fam["search"] if r.status == "ok"]
        if ok:
            body = [(r.model, r.kernel, _t(r.seconds), r.extra.get("evaluations", "-"), f"{r.ratio:.1f}",
                     _t(r.extra.get("per_evaluation_s")), _t(r.extra.get("projected_10000_s")),
                     _pct(r.extra.get("in_compiled")), r.notes) for r in ok]
            print(_table(("model", "kernel", "wall", "evaluations", "eval/s", "per eval", "10k evals", "in_C", "notes"),
                         body))
        print("\n".join(_others(fam["search"])))

    if fam.get("sweep"):
        print("\n== 5b. Sweep throughput (local process pool)")
        ok = [r for r in fam["sweep"] if r.status == "ok"]
        if ok:
            body = [(r.name, f"{r.extra['points_per_minute']:.2f}", _t(r.seconds), _x(r.ratio)) for r in ok]
            print(_table(("workers", "points/min", "per point", "vs 1 worker"), body))
        print("\n".join(_others(fam["sweep"])))

    if fam.get("native"):
        print("\n== 6. py-spy --native samples: where the time goes")
        ok = [r for r in fam["native"] if r.status == "ok"]
        if ok:
            body = [(r.model, r.kernel, r.name, r.phase or "-", _pct(r.ratio), _pct(r.extra["share_pinocchio"]),
                     _pct(r.extra["share_numpy"]), _pct(r.extra["share_compiled_kernel"]), _pct(r.extra["share_gc"]),
                     _pct(r.extra["share_interpreter"]), r.extra["samples"],
                     _x(r.extra.get("slowdown")) + (" PERTURBED" if r.extra.get("perturbed") else "")) for r in ok]
            print(_table(("model", "kernel", "row", "phase", "compiled", "pinocchio", "numpy", "kernel ext", "gc",
                          "interpreter", "samples", "sampled/unsampled"), body))
        print("\n".join(_others(fam["native"])))
    other = [r for name, rs in fam.items() if name not in FAMILIES for r in rs]
    if other:
        print("\n== other")
        print("\n".join(_others(other)))
