"""How the local refinement treats the cost's absolute values: the forms measured against each
other (``python tools/refinement_forms.py [--compute] [--check]``).

The cost of transport sums absolute values (each joint impulse's work under the actuator-work
cost), each with a kink where its term crosses zero. :func:`pinospine.refine_gait` offers three
treatments (``absolute=``): ``direct`` (the cost itself, kinks and all), ``epigraph`` (one
slack per term, two smooth inequalities each) and ``chained`` (half the budget direct, the rest
in epigraph form from where it ended). ``--compute`` refines, under the actuator-work
formulation and with 1500 evaluations each, the stored eq. 3.11 study gait (docs/study/
kinetic_energy.jsonl.gz, the starts the `default` study variant is computed from) at every
convergence point (:data:`pinospine.study.CONVERGENCE_POINTS`) with each form, writes
``docs/study/refinement-forms.csv`` and then the table between ``<!-- refinement-forms -->``
and ``<!-- end refinement-forms -->`` in docs/search.md from that file (``--check``: exit 1
when the table is not what the file gives).
"""

from __future__ import annotations

import argparse
import csv
import gzip
import json
import math
import re
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "search.md"
CSV = ROOT / "docs" / "study" / "refinement-forms.csv"
STARTS = ROOT / "docs" / "study" / "kinetic_energy.jsonl.gz"
FORMS = ("direct", "epigraph", "chained")
BUDGET = 1500
BLOCK = re.compile(r"(<!-- refinement-forms -->\n)(?P<body>.*?)(<!-- end refinement-forms -->)", re.S)
FIELDS = ("model", "speed", "stride_frequency", "start", "form", "feasible", "cost_of_transport", "evaluations",
          "wall_time", "status")


def _starts() -> dict[tuple[str, float, float], list[float]]:
    from pinospine.study import CONVERGENCE_POINTS

    want = {(m, v, sf) for m, pts in CONVERGENCE_POINTS.items() for v, sf in pts}
    out = {}
    with gzip.open(STARTS, "rt") as f:
        for line in f:
            r = json.loads(line)
            key = (r["model"], float(r["speed"]), float(r["stride_frequency"]))
            if key in want and r["stage"] == "optimisation" and r["feasible"]:
                out[key] = json.loads(r["gait"])["decision"]
    return dict(sorted(out.items(), key=lambda kv: (kv[0][0] != "rigid", kv[0][1], kv[0][2])))


def _one(args) -> list[dict]:
    import os

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import pinospine as ps
    from pinospine.study import ACTUATOR_WORK  # the measure its stored results were computed under

    (model, v, sf), x = args
    rows = []
    for form in FORMS:
        t0 = time.perf_counter()
        ref = ps.refine_gait(model, v, sf, x, budget=BUDGET, absolute=form, formulation=ACTUATOR_WORK)
        rows.append({"model": model, "speed": v, "stride_frequency": sf, "start": ref.start.cost_of_transport,
                     "form": form, "feasible": int(bool(ref.gait.feasible)),
                     "cost_of_transport": ref.gait.cost_of_transport, "evaluations": ref.evaluations,
                     "wall_time": f"{time.perf_counter() - t0:.1f}", "status": ref.status})
    return rows


def compute(workers: int = 1) -> None:
    from concurrent.futures import ProcessPoolExecutor

    jobs = list(_starts().items())
    with ProcessPoolExecutor(max_workers=workers) as pool:
        rows = [r for out in pool.map(_one, jobs) for r in out]
    CSV.parent.mkdir(parents=True, exist_ok=True)
    with CSV.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        w.writerows(rows)
    print(f"{len(jobs)} points x {len(FORMS)} forms -> {CSV.relative_to(ROOT)}")


def table() -> str:
    if not CSV.is_file():
        return "(not measured yet: `python tools/refinement_forms.py --compute`)\n"
    by: dict[tuple, dict[str, dict]] = {}
    with CSV.open(newline="") as f:
        for r in csv.DictReader(f):
            by.setdefault((r["model"], float(r["speed"]), float(r["stride_frequency"]), float(r["start"])),
                          {})[r["form"]] = r
    lines = ["| model | speed m/s | SF 1/s | start CoT | " + " | ".join(f"{f} CoT (ratio)" for f in FORMS)
             + " | best |", "| --- | --- | --- | --- | " + " | ".join("---" for _ in FORMS) + " | --- |"]
    wins = dict.fromkeys(FORMS, 0)
    ratios: dict[str, list[float]] = {f: [] for f in FORMS}
    for (model, v, sf, start), forms in by.items():
        cells, best = [], None
        for f in FORMS:
            r = forms.get(f)
            if r is None or r["feasible"] != "1":
                cells.append("–")
                continue
            c = float(r["cost_of_transport"])
            ratios[f].append(c / start)
            cells.append(f"{c:.3f} ({c / start:.2f})")
            if best is None or c < best[1] - 1e-9 * start:
                best = (f, c)
        for f in FORMS:  # ties (within 1e-9 of the start) count for every form that reached it
            r = forms.get(f)
            ok = r is not None and r["feasible"] == "1"
            if best and ok and float(r["cost_of_transport"]) <= best[1] + 1e-9 * start:
                wins[f] += 1
        lines.append(f"| {model} | {v:g} | {sf:g} | {start:.3f} | " + " | ".join(cells)
                     + f" | {best[0] if best else '–'} |")
    med = {f: sorted(v)[len(v) // 2] if v else math.nan for f, v in ratios.items()}
    lines.append("")
    lines.append(f"Over {len(by)} points: the least CoT (ties included) by "
                 + ", ".join(f"`{f}` at {wins[f]}" for f in FORMS) + "; median refined/start ratio "
                 + ", ".join(f"`{f}` {med[f]:.2f}" for f in FORMS) + ".")
    return "\n".join(lines) + "\n"


def render(text: str) -> str:
    return BLOCK.sub(lambda mo: mo.group(1) + table() + mo.group(3), text)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--compute", action="store_true", help="measure again first (about 15 core-minutes)")
    ap.add_argument("--workers", type=int, default=1, help="--compute: worker processes (default 1)")
    ap.add_argument("--check", action="store_true", help="exit 1 if docs/search.md's table is out of date")
    args = ap.parse_args(argv)
    if args.compute:
        compute(args.workers)
    text = DOC.read_text()
    new = render(text)
    if args.check:
        if new != text:
            print("out of date: docs/search.md (python tools/refinement_forms.py)")
            return 1
        return 0
    if new != text:
        DOC.write_text(new)
        print("regenerated: docs/search.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
