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


PAPER_BLOCK = re.compile(r"(<!-- paper-comparison -->\n)(?P<body>.*?)(<!-- end paper-comparison -->)", re.S)


def paper_table(path: Path = CSV) -> str:
    """Annealing at the paper budget against quick annealing + refinement, search by search (the
    same point and annealer seed, the same starts): per model, the pairs, how often each ended
    feasible, the median evaluations and wall time of each, and the median and worst ratio of the
    refined search's CoT to the paper annealing's (feasible pairs), with how many came within 1 %
    of it or below."""
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    by = {(r["model"], r["speed"], r["stride_frequency"], r["rng"], r["budget"]): r for r in rows}
    out = ["| model | pairs (points) | feasible: paper / quick+refine | median evaluations: paper / quick+refine | "
           "median wall time s: paper / quick+refine | quick+refine CoT / paper CoT: median (worst) | "
           "quick+refine within 1 % of paper or below |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for model in ("rigid", "articulated"):
        pairs = [(r, by.get((model, r["speed"], r["stride_frequency"], r["rng"], "quick+refine")))
                 for (mm, _, _, _, b), r in by.items() if mm == model and b == "paper"]
        pairs = [(a, b) for a, b in pairs if b is not None]
        if not pairs:
            continue
        points = {(a["speed"], a["stride_frequency"]) for a, _ in pairs}
        both = [(a, b) for a, b in pairs if a["feasible"] == "1" and b["feasible"] == "1"]
        ratios = [float(b["cost_of_transport"]) / float(a["cost_of_transport"]) for a, b in both]

        def med(key, which, pairs=pairs):
            return statistics.median(float(p[which][key]) for p in pairs)

        out.append(f"| {model} | {len(pairs)} ({len(points)}) | {sum(a['feasible'] == '1' for a, _ in pairs)} / "
                   f"{sum(b['feasible'] == '1' for _, b in pairs)} | {med('evaluations', 0):.0f} / "
                   f"{med('evaluations', 1):.0f} | {med('wall_time', 0):.0f} / {med('wall_time', 1):.0f} | "
                   + (f"{statistics.median(ratios):.2f} ({max(ratios):.2f}) | {sum(x <= 1.01 for x in ratios)} of "
                      f"{len(ratios)} |" if ratios else "– | – |"))
    if len(out) == 2:
        return "Not computed yet (`pinospine study convergence default --budgets paper --paper-points`).\n"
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
    new = text[:m.start("body")] + body + text[m.end("body"):]
    p = PAPER_BLOCK.search(new)
    if p is not None:
        new = new[:p.start("body")] + paper_table() + new[p.end("body"):]
    if args.check:
        return 0 if new == text else 1
    DOC.write_text(new)
    print(f"rewrote the search-effort tables in {DOC}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
