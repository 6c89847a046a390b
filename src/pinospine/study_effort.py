"""The study report's search-effort sections (``docs/study.md``): how far the stored gaits are
from converged — the best CoT against budget and annealer seed at the convergence points, and
what the local refinement passes changed. The report's answer and comparisons of the backs are
in :mod:`pinospine.study_report`, which writes these sections into the same page.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from .markdown_tables import _f, _table
from .study import VARIANTS, paths, read_summary

MODELS = ("rigid", "articulated")


def not_extended(rows: list[dict], extended: list[dict]) -> list[dict]:
    """The rows of a variant that :attr:`Variant.extends` another which are its own: those not
    also among ``extended`` (the other variant's rows) as the same point with the same outcome
    (feasibility and CoT to 1e-12 relative), i.e. the points it searched or improved itself."""
    def key(r):
        return (r["model"], round(float(r["speed"]), 6), round(float(r["stride_frequency"]), 6))

    theirs = {key(r): r for r in extended}

    def same(r, o):
        a, b = float(r["cost_of_transport"]), float(o["cost_of_transport"])
        return bool(r["feasible"]) == bool(o["feasible"]) and (a == b or abs(a - b) <= 1e-12 * abs(b)
                                                             or (math.isnan(a) and math.isnan(b)))
    return [r for r in rows if key(r) not in theirs or not same(r, theirs[key(r)])]


def convergence_section(root: str | Path, variant_name: str = "default") -> str:
    """Best CoT against search effort at the convergence points (docs/study/convergence-*.csv):
    per point and budget the least feasible CoT over the annealer seeds and its spread (max -
    min over the feasible seeds, relative to the least), and how far the least CoT moved from
    one budget to the next."""
    import csv

    path = Path(root) / "docs" / "study" / f"convergence-{variant_name}.csv"
    if not path.exists():
        return f"Not computed yet (`pinospine study convergence {variant_name}`)."
    by = defaultdict(list)
    with path.open(newline="") as f:
        for r in csv.DictReader(f):
            by[(r["model"], float(r["speed"]), float(r["stride_frequency"]), r["budget"])].append(r)
    order = ("quick", "quick+refine", "standard", "standard+refine", "paper", "paper+refine")
    budgets = [b for b in order if any(k[3] == b for k in by)]
    # the study's own stored gait at each point (docs/study/<variant>.csv), for comparison
    study_cot = {(r["model"], r["speed"], r["stride_frequency"]): r["cost_of_transport"]
                 for r in read_summary(variant_name, root) if r["feasible"] == 1.0}
    table = []
    for (m, sp, sf) in sorted({k[:3] for k in by}):
        every = [float(r["cost_of_transport"]) for b in budgets for r in by.get((m, sp, sf, b), [])
                 if r["feasible"] == "1"]
        best_ever = min(every) if every else math.nan
        cells, prev, moves = [], None, []
        for b in budgets:
            rs = by.get((m, sp, sf, b), [])
            cots = [float(r["cost_of_transport"]) for r in rs if r["feasible"] == "1"]
            if not rs:
                cells.append("–")
                continue
            if not cots:
                cells.append(f"none feasible ({len(rs)} rng)")
                continue
            lo = min(cots)
            spread = (max(cots) - lo) / lo if lo > 0 else math.nan
            ev = sorted(float(r["evaluations"]) for r in rs)[len(rs) // 2]
            wt = sorted(float(r["wall_time"]) for r in rs)[len(rs) // 2]
            near = sum(1 for c in cots if c <= 1.01 * best_ever)
            cells.append(f"{lo:.4f} ({len(cots)}/{len(rs)} rng, spread {100 * spread:.0f} %, {near} within 1 % of "
                         f"the best found; {ev:.0f} ev., {wt:.0f} s)")
            if prev is not None:
                moves.append(f"{100 * (lo - prev) / prev:+.1f} %")
            prev = lo
        stored = study_cot.get((m, sp, sf), math.nan)
        vs = f"{stored:.4f} ({100 * (stored - best_ever) / best_ever:+.0f} % against the best here)" \
            if math.isfinite(stored) and math.isfinite(best_ever) else "–"
        table.append([m, _f(sp, "g"), _f(sf, "g")] + cells + [", ".join(moves) or "–", vs])
    return _table(["model", "speed m/s", "SF 1/s"] + [f"best CoT, {b}" for b in budgets]
                  + ["change of the best between columns", "the study's stored gait"], table)


def refinement_rows(root: str | Path, name: str) -> list[dict]:
    """Per refined point of variant ``name`` (from its committed export's attempts): model,
    speed, stride frequency, the CoT before the pass (the stored annealed gait's), after, and
    the refinement's evaluations."""
    import gzip
    import json

    path = paths(name, root)["export"]
    if not path.exists():
        return []
    out = []
    with gzip.open(path, "rt") as f:
        for line in f:
            r = json.loads(line)
            if r["stage"] != "optimisation" or "+refine" not in str(r.get("budget")):
                continue
            tries = [a for a in json.loads(r.get("attempts") or "[]") if a.get("budget") == "refine"]
            if not tries:
                continue
            before = tries[0].get("cost_of_transport_before")
            searches = [a for a in json.loads(r.get("attempts") or "[]") if a.get("budget") != "refine"]
            # the annealed gait was feasible when a search attempt of the point was (the store keeps
            # the best attempt); a pass that made an infeasible point feasible has no ratio
            was_feasible = tries[0].get("feasible_before", any(a.get("feasible") for a in searches))
            out.append({"model": r["model"], "speed": r["speed"], "stride_frequency": r["stride_frequency"],
                        "before": before if was_feasible and before is not None else math.nan,
                        "made_feasible": bool(r["feasible"]) and not was_feasible,
                        "after": r["cost_of_transport"] if r["feasible"] else math.nan,
                        "feasible": bool(r["feasible"]), "evaluations": sum(a["evaluations"] for a in tries)})
    return out


def refinement_section(root: str | Path = ".") -> str:
    """What the refinement pass changed, per variant and model: points refined, points whose
    gait it made cheaper, and the median and range of the after/before CoT ratio."""
    table = []
    for name in VARIANTS:
        if VARIANTS[name].source is not None:  # its starts were another variant's gaits, under another measure
            continue
        rows = refinement_rows(root, name)
        if VARIANTS[name].extends is not None:  # the extended variant's points are not this one's work
            theirs = refinement_rows(root, VARIANTS[name].extends)  # read once, not once per row
            rows = [r for r in rows if r not in theirs]
        for m in MODELS:
            rs = [r for r in rows if r["model"] == m]
            if not rs:
                continue
            pairs = [(r["before"], r["after"]) for r in rs
                     if r["before"] is not None and math.isfinite(r["before"] or math.nan)
                     and math.isfinite(r["after"])]
            ratio = np.array([a / b for b, a in pairs if b > 0])
            cheaper = int(np.sum(ratio < 1 - 1e-9)) if len(ratio) else 0
            ev = np.median([r["evaluations"] for r in rs])
            made = sum(r["made_feasible"] for r in rs)
            table.append([f"`{name}`", m, str(len(rs)), str(cheaper), str(made),
                          _f(float(np.median(ratio)), ".2f") if len(ratio) else "–",
                          f"{_f(float(ratio.min()), '.2f')}–{_f(float(ratio.max()), '.2f')}" if len(ratio) else "–",
                          f"{ev:.0f}"])
    if not table:
        return "No refinement pass yet (`pinospine study refine VARIANT`)."
    return _table(["variant", "model", "points refined", "made cheaper", "made feasible", "median CoT after / before",
                   "range", "median evaluations"], table)


def pooled_variants(formulation=None) -> list[str]:
    """The study's variants computed under ``formulation`` (default: the actuator-work formulation,
    ``study.ACTUATOR_WORK``, the one most variants computed), each an independent search (or
    refinement pass) of the same problem at the points it covers."""
    from .study import ACTUATOR_WORK

    formulation = ACTUATOR_WORK if formulation is None else formulation
    return [name for name, v in VARIANTS.items() if v.formulation == formulation]


def pooled_section(all_rows: dict[str, list[dict]], formulation=None) -> str:
    """Every stored gait of ``formulation`` (default: the actuator-work formulation, as
    :func:`pooled_variants`) pooled over the variants that computed it:
    per model and speed the least CoT any of them found (its stride frequency, the variant, how
    many of them found a feasible gait at that point and the range of their CoT there), the
    articulated/rigid ratio per speed of those least CoT, and per model how far independent
    searches of one point disagree (max / min CoT over the variants feasible at the point). The
    same gait stored by two variants (one started from the other's store) counts once. The ratio
    is also given on the dissertation's own stride frequencies of each back
    (:data:`pinospine.sweep.PAPER_FREQUENCIES`), with the two best gaits' stride frequencies."""
    names = [n for n in pooled_variants(formulation) if all_rows.get(n)]
    if len(names) < 2:
        return "Not computed yet (fewer than two variants of this formulation have stored points)."
    by = defaultdict(list)  # (model, speed, sf) -> [(cot, variant)]
    for n in names:
        for r in all_rows[n]:
            c = r["cost_of_transport"]
            if not (r["feasible"] and math.isfinite(c) and c > 0):
                continue
            found = by[(r["model"], round(r["speed"], 6), round(r["stride_frequency"], 6))]
            # a variant that started from another's store (common_grid extends default_searched) holds
            # the same gaits: one search, counted once, under the variant listed first
            if not any(abs(c - cc) <= 1e-9 * cc for cc, _ in found):
                found.append((c, n))
    best = {}
    for (m, sp, sf), found in by.items():
        cot, n = min(found)
        if (m, sp) not in best or cot < best[(m, sp)][0]:
            best[(m, sp)] = (cot, sf, n, found)
    speeds = sorted({sp for _, sp in best})
    table = []
    for m in MODELS:
        for sp in speeds:
            if (m, sp) not in best:
                table.append([m, _f(sp, "g"), "–", "–", "–", "–", "–"])
                continue
            cot, sf, n, found = best[(m, sp)]
            cots = [c for c, _ in found]
            table.append([m, _f(sp, "g"), _f(cot, ".3f"), _f(sf, "g"), f"`{n}`", str(len(found)),
                          f"{_f(min(cots), '.3f')}–{_f(max(cots), '.3f')}"])
    ratio = []
    for sp in speeds:
        a, r = best.get(("articulated", sp)), best.get(("rigid", sp))
        ratio.append(f"{_f(sp, 'g')}: {_f(a[0] / r[0], '.2f') if a and r else '–'}")
    # the same on the dissertation's own stride frequencies of each back
    from .study_ranges import on_dissertation_range
    from .sweep import PAPER_FREQUENCIES

    best_own = {}
    for (m, sp, sf), found in by.items():
        if on_dissertation_range(m, sf) and ((m, sp) not in best_own or min(found)[0] < best_own[(m, sp)][0]):
            best_own[(m, sp)] = (min(found)[0], sf)
    ratio_own = []
    for sp in speeds:
        a, r = best_own.get(("articulated", sp)), best_own.get(("rigid", sp))
        cell = f"{_f(a[0] / r[0], '.2f')} ({_f(a[1], 'g')} / {_f(r[1], 'g')})" if a and r else "–"
        ratio_own.append(f"{_f(sp, 'g')}: {cell}")
    spread = []
    for m in MODELS:
        s = np.array([max(c for c, _ in f) / min(c for c, _ in f) for (mm, _, _), f in by.items()
                      if mm == m and len(f) >= 2])
        if len(s):
            spread.append([m, str(len(s)), _f(float(np.median(s)), ".2f"), _f(float(np.percentile(s, 90)), ".2f"),
                           _f(float(s.max()), ".2f")])
    # each variant against the least CoT of the pooled variants at the points it found feasible
    agree = []
    for n in names:
        for m in MODELS:
            rr = np.array([c / min(cc for cc, _ in f) for (mm, _, _), f in by.items() if mm == m and len(f) >= 2
                           for c, nn in f if nn == n])
            if len(rr):
                agree.append([f"`{n}`", m, str(len(rr)), _f(float(np.median(rr)), ".2f"),
                              str(int(np.sum(rr <= 1.01))), str(int(np.sum(rr <= 1.1)))])
    return ("Variants pooled: " + ", ".join(f"`{n}`" for n in names) + ".\n\n"
            + _table(["model", "speed (m/s)", "least CoT found", "at stride frequency (/s)", "found by",
                      "variants feasible at that point", "their CoT there"], table)
            + "\n\nArticulated/rigid ratio of those least CoT per speed: " + "; ".join(ratio) + " m/s.\n\n"
            + "The same on the dissertation's own stride frequencies of each back (rigid "
              f"{_f(min(PAPER_FREQUENCIES['rigid']), 'g')}–{_f(max(PAPER_FREQUENCIES['rigid']), 'g')}, articulated "
              f"{_f(min(PAPER_FREQUENCIES['articulated']), 'g')}–{_f(max(PAPER_FREQUENCIES['articulated']), 'g')} "
              "strides/s; in brackets the articulated and the rigid best's stride frequency): "
            + "; ".join(ratio_own) + " m/s.\n\n"
            + "How far independent searches of one point disagree (points where at least two of the pooled "
              "variants found a feasible gait; max / min of their CoT):\n\n"
            + _table(["model", "points", "median max / min", "90th percentile", "largest"], spread)
            + "\n\nEach variant against the least CoT of all of them, at those points (a gait two variants share "
              "counts for the one listed first):\n\n"
            + _table(["variant", "model", "points", "median CoT / least", "within 1 %", "within 10 %"], agree))
