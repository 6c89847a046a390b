"""The local refinement with exact gradients against forward differences, from the same starts
(``python tools/refinement_gradients.py [--budget N]``).

For each point the start is the `kinetic_energy` study variant's stored gait
(docs/study/kinetic_energy.jsonl.gz: eq. 3.11's optimum, the kind of start the `default` variant
is refined from). It is refined under the actuator-work formulation (the default then) with
``refine_gait(gradients="exact")`` and ``gradients="differences"``, the same budget. The tool
prints one markdown row per point and method: the start's cost of transport, the result's, the
evaluations used, SLSQP's iterations and why it stopped, and the wall time.
"""

from __future__ import annotations

import argparse
import gzip
import json
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STARTS = ROOT / "docs" / "study" / "kinetic_energy.jsonl.gz"
POINTS = (("rigid", 7.5, 1.5), ("articulated", 7.5, 2.89))


def start(model: str, speed: float, sf: float) -> list[float]:
    with gzip.open(STARTS, "rt") as f:
        for line in f:
            r = json.loads(line)
            if (r["model"], r["speed"], round(r["stride_frequency"], 6), r["stage"]) == (model, speed, sf,
                                                                                           "optimisation"):
                return json.loads(r["gait"])["decision"]
    raise SystemExit(f"no stored {model} gait at {speed} m/s, {sf} /s in {STARTS}")


def main(argv=None) -> int:
    import pinospine as ps
    from pinospine.study import ACTUATOR_WORK  # the measure its stored results were computed under

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=int, default=1500, help="evaluations per refinement (default: %(default)s)")
    args = ap.parse_args(argv)
    print("| model | speed m/s | SF 1/s | gradients | start CoT | refined CoT | feasible | evaluations | iterations | "
          "stopped | wall time s |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for model, speed, sf in POINTS:
        x = start(model, speed, sf)
        for method in ("exact", "differences"):
            t0 = time.perf_counter()
            r = ps.refine_gait(model, speed, sf, x, budget=args.budget, gradients=method,
                               formulation=ACTUATOR_WORK)
            print(f"| {model} | {speed:g} | {sf:g} | {method} | {r.start.cost_of_transport:.4f} | "
                  f"{r.gait.cost_of_transport:.4f} | {r.gait.feasible} | {r.evaluations} | {r.iterations} | "
                  f"{r.status} | {time.perf_counter() - t0:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
