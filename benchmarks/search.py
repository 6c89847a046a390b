"""Family ``search``: one gait search point, per model and available kernel.

One ``ps.search_gait(m, speed, sf, budget=B, rng=0, progress=False, refine=False)`` (the
annealing alone; the refinement is measured by :mod:`benchmarks.derivatives`) at the reference point
(``B`` = the ``quick`` budget, 300 + 150 gait evaluations, in a full run; 12 evaluations with
``--quick``, a functional check that still gives evaluations per second). Reports wall time,
evaluations (``SearchResult.evaluations``), evaluations per second, the mean wall time per
evaluation and the projected wall time of a 10,000-evaluation search, and, from a second,
instrumented run of the same (deterministic) search, the share of its time in compiled code
(``in_compiled``: Pinocchio's functions and the kernel's entry points, the method of
:mod:`benchmarks.instrument`), every Pinocchio call and the kernel entry calls. One sample per
row (a search is long and deterministic).
"""

from __future__ import annotations

import time

import pinospine as ps

from .common import Row, Settings, errored
from .instrument import time_in_compiled
from .problems import kernel_for, use_kernel


def run(refs, kernel_names: dict, settings: Settings, log=print) -> list[Row]:
    budget = 12 if settings.quick else "quick"
    rows = []
    for ref in refs:
        m = ref.model

        def search(m=m, ref=ref):
            return ps.search_gait(m, ref.speed, ref.stride_frequency, budget=budget, rng=0, progress=False,
                                  refine=False)  # the annealing's evaluations per second

        for kname in kernel_names[m.name]:
            try:
                with use_kernel(m, kernel_for(m, kname)):
                    t0 = time.perf_counter()
                    r = search()
                    wall = time.perf_counter() - t0
                # the same search again with Pinocchio and the kernel instrumented (its own wall)
                inst = time_in_compiled(search, m, kernel_for(m, kname))
            except Exception as exc:
                rows.append(errored("search", "search_gait", exc, model=m.name, kernel=kname))
                continue
            n = r.evaluations or None
            per = wall / n if n else None
            rows.append(Row("search", "search_gait", model=m.name, kernel=kname, seconds=wall,
                            ratio=(n / wall) if n else None, ratio_desc="evaluations per second",
                            notes=f"budget {budget!r}, rng 0, one sample",
                            extra={"evaluations": n, "per_evaluation_s": per,
                                   "projected_10000_s": per * 10000 if per else None,
                                   "feasible": bool(r.best.feasible),
                                   "cost_of_transport": float(r.best.cost_of_transport),
                                   "in_compiled": inst["share"], "compiled_s": inst["seconds"],
                                   "instrumented_wall_s": inst["wall"], "pinocchio_calls_all": inst["pinocchio_calls"],
                                   "kernel_entry_calls": inst["kernel_entry"], "pinocchio_top": inst["top"]}))
            log(f"  search {m.name:11s} {kname:8s} {wall:.1f} s, {n} evaluations, "
                f"{(n / wall) if n else float('nan'):.1f} /s, in_C {inst['share']:.0%}")
    return rows
