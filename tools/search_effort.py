"""Annealing alone against annealing + local refinement, by search effort: the table between
``<!-- search-effort -->`` and ``<!-- end search-effort -->`` in docs/search.md, written from
the convergence searches of the `default` study variant (``docs/study/convergence-default.csv``,
written by ``pinospine study convergence default [--refine] [--budgets ...] [--paper-points]``).

``python tools/search_effort.py`` rewrites the table; ``--check`` exits 1 when it is not what the
file gives. Per model and budget label (``quick``, ``quick+refine``, ...): the searches made, how
many ended feasible, the median evaluations and wall time, the median ratio of a search's cost of
transport to the best any search found at its point (1.00: the best), and how many searches came
within 1 % of that best.
"""

from __future__ import annotations

import argparse
import csv
import re
import statistics
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "search.md"
CSV = ROOT / "docs" / "study" / "convergence-default.csv"
BLOCK = re.compile(r"(<!-- search-effort -->\n)(?P<body>.*?)(<!-- end search-effort -->)", re.S)
ORDER = ("quick", "quick+refine", "standard", "standard+refine", "paper", "paper+refine")


def table(path: Path = CSV) -> str:
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    best: dict[tuple, float] = {}
    for r in rows:
        if r["feasible"] == "1":
            k = (r["model"], r["speed"], r["stride_frequency"])
            best[k] = min(best.get(k, float("inf")), float(r["cost_of_transport"]))
    groups = defaultdict(list)
    for r in rows:
        groups[(r["model"], r["budget"])].append(r)
    out = ["| model | search | searches (points) | feasible | median evaluations | median wall time s | "
           "median CoT / best found | within 1 % of the best |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for model in ("rigid", "articulated"):
        for b in ORDER:
            rs = groups.get((model, b))
            if not rs:
                continue
            points = {(r["speed"], r["stride_frequency"]) for r in rs}
            feas = [r for r in rs if r["feasible"] == "1"]
            ratios = [float(r["cost_of_transport"]) / best[(model, r["speed"], r["stride_frequency"])] for r in feas]
            near = sum(1 for x in ratios if x <= 1.01)
            out.append(f"| {model} | `{b}` | {len(rs)} ({len(points)}) | {len(feas)} | "
                       f"{statistics.median(float(r['evaluations']) for r in rs):.0f} | "
                       f"{statistics.median(float(r['wall_time']) for r in rs):.0f} | "
                       f"{statistics.median(ratios):.2f} | {near} |" if ratios else
                       f"| {model} | `{b}` | {len(rs)} ({len(points)}) | 0 | – | – | – | 0 |")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 when docs/search.md's table is stale")
    args = ap.parse_args(argv)
    text = DOC.read_text()
    m = BLOCK.search(text)
    if m is None:
        print(f"{DOC}: no <!-- search-effort --> block", file=sys.stderr)
        return 1
    body = table()
    if args.check:
        return 0 if m.group("body") == body else 1
    DOC.write_text(text[:m.start("body")] + body + text[m.end("body"):])
    print(f"rewrote the search-effort table in {DOC}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
