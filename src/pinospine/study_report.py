"""``docs/study.md`` from the committed study summaries (``docs/study/<variant>.csv``).

Every table and every number in the page is computed here from those files
(``pinospine study report``); nothing is typed by hand. The page says how complete each
variant is, so a partial study reads as one.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from .constraints import IMPULSE_LIMIT
from .formulation import Formulation
from .markdown_tables import _f, _table
from .models import GRAVITY
from .study import VARIANTS, paths, read_summary
from .study_effort import convergence_section, not_extended, pooled_section, refinement_section
from .study_mechanism import SHARED_FREQUENCY, mechanism_section
from .study_ranges import best_by_speed, dissertation_range_table, matched_table, ratios
from .sweep import PAPER_FREQUENCIES, PAPER_SPEEDS

ABSOLUTE_POWER = Formulation(cost="absolute_power")  # the default formulation for a few hours of 2026-12-22
ABSOLUTE_POWER_ANKLE = Formulation(cost="absolute_power_ankle")  # the default since 2026-12-22, afternoon
MODELS = ("rigid", "articulated")
MASS = 24.0  # kg, both built-in models (docs/models.md)


def coverage(rows: list[dict], model: str, speed: float | None = None) -> tuple[int, int]:
    sel = [r for r in rows if r["model"] == model and (speed is None or r["speed"] == speed)]
    return sum(1 for r in sel if r["feasible"]), len(sel)


def impulse_limited_cot(rows: list[dict], model: str, speed: float, limit: float = IMPULSE_LIMIT):
    """The dissertation's after-the-fact correction (§3.1.8.1): fit the largest vertical impulse
    and the CoT of the feasible points of one speed against stride frequency (straight lines,
    least squares) and read the CoT where the fitted impulse reaches ``limit``. Returns
    ``(stride frequency, CoT)`` or None (fewer than 3 feasible points, a flat impulse fit, or a
    crossing outside the stride frequencies computed)."""
    sel = [r for r in rows if r["model"] == model and r["speed"] == speed and r["feasible"]
           and math.isfinite(r["max_vertical_impulse"]) and math.isfinite(r["cost_of_transport"])]
    if len(sel) < 3:
        return None
    sf = np.array([r["stride_frequency"] for r in sel])
    imp = np.abs(np.array([r["max_vertical_impulse"] for r in sel]))
    cot = np.array([r["cost_of_transport"] for r in sel])
    a1, b1 = np.polyfit(sf, imp, 1)
    a2, b2 = np.polyfit(sf, cot, 1)
    if abs(a1) < 1e-12:
        return None
    x = (limit - b1) / a1
    if not (sf.min() - 1e-9 <= x <= sf.max() + 1e-9):
        return None
    return float(x), float(a2 * x + b2)


def stance_ms(row: dict) -> float:
    """Mean duration of the stride's two stances (ms): the stance fraction of the period, halved."""
    return 1e3 * row["stance_fraction"] / row["stride_frequency"] / 2.0


# the summary column of each cost measure
MEASURE_COLUMN = {"actuator_work": "actuator_work", "kinetic_energy": "kinetic_energy_work",
                  "joint_work": "joint_work", "absolute_power": "absolute_power_work",
                  "absolute_power_ankle": "absolute_power_ankle_work"}


def other_cot(row: dict, measure: str) -> float:
    """The cost of transport of a stored gait under ``measure`` (``"actuator_work"``,
    ``"kinetic_energy_work"``, ``"joint_work"`` or ``"absolute_power_work"``, all in the summary):
    that work over m g SL (the models' 24 kg)."""
    w = row.get(measure)
    if w is None or not math.isfinite(w):
        return math.nan
    return w / (MASS * GRAVITY * row["speed"] / row["stride_frequency"])


def variant_section(name: str, rows: list[dict]) -> str:
    v = VARIANTS[name]
    lines = [f"### `{name}` — {v.purpose}", ""]
    f = v.formulation
    extra = "; ".join(f"{m} {', '.join(_f(x, 'g') for x in fs)}" for m, fs in v.extra_frequencies)
    lines.append(f"Formulation: `{f.key()}`{'' if f.physical else ' — **NON-PHYSICAL**'}; grid: "
                 f"{'every other speed and stride frequency of' if v.thin else 'all of'} the dissertation's"
                 + (f", plus stride frequencies (1/s) {extra}." if extra else "."))
    total = {m: len(v.speeds()) * len(v.frequencies(m)) for m in MODELS}
    done = {m: coverage(rows, m) for m in MODELS}
    lines.append("Stored: " + "; ".join(f"{m} {done[m][1]} of {total[m]} points, {done[m][0]} feasible "
                                          f"({_f(100 * done[m][0] / total[m], '.0f')} % of the grid)"
                                          for m in MODELS) + ".")
    lines.append("")
    best = best_by_speed(rows)
    measures = {"actuator_work": ("actuator_work", "that gait's actuator-work CoT"),
                "kinetic_energy": ("kinetic_energy_work", "that gait's eq. 3.11 CoT"),
                "joint_work": ("joint_work", "that gait's joint-work CoT"),
                "absolute_power": ("absolute_power_work", "that gait's absolute-power CoT"),
                "absolute_power_ankle": ("absolute_power_ankle_work", "that gait's CoT with the ankle actuated")}
    # the other measures the variant's summary holds (older summaries lack the newer ones)
    others = [mv for c, mv in measures.items() if c != f.cost
              and any(math.isfinite(r.get(mv[0], math.nan)) for r in rows)]
    header = ["model", "speed m/s", "feasible / stored", "best CoT", "at SF 1/s", "max vertical impulse N·s",
              "max impulsive torque N·m·s (joint@transition)", "mid-flight joint impulse N·m·s", "stance fraction",
              "mean stance ms", "largest work share"] + [label for _, label in others]
    table = []
    for m in MODELS:
        for s in v.speeds():
            k, n = coverage(rows, m, s)
            b = best.get((m, s))
            if b is None:
                table.append([m, _f(s, "g"), f"{k} / {n}"] + ["–"] * (len(header) - 3))
                continue
            table.append([m, _f(s, "g"), f"{k} / {n}", _f(b["cost_of_transport"], ".4f"),
                          _f(b["stride_frequency"], "g"), _f(abs(b["max_vertical_impulse"]), ".1f"),
                          f"{_f(b['max_impulsive_torque'], '.2f')} ({b['max_impulsive_torque_joint']}@"
                          f"{b['max_impulsive_torque_where']})", _f(b["midflight_joint_impulse"], ".2f"),
                          _f(b["stance_fraction"], ".2f"), _f(stance_ms(b), ".1f"),
                          f"{b['dominant_part']} {_f(100 * b['dominant_share'], '.0f')} %"]
                         + [_f(other_cot(b, metric), ".4f") for metric, _ in others])
    lines.append(_table(header, table))
    lines.append("")
    lines.append(ratio_table(rows, v.speeds()))
    lines.append("")
    if v.extra_frequencies:
        lines += ["Within the dissertation's stride-frequency ranges alone (each back's own: rigid "
                  f"{_f(PAPER_FREQUENCIES['rigid'][0], 'g')}–{_f(PAPER_FREQUENCIES['rigid'][-1], 'g')}, articulated "
                  f"{_f(PAPER_FREQUENCIES['articulated'][0], 'g')}–{_f(PAPER_FREQUENCIES['articulated'][-1], 'g')} "
                  "strides/s), against the whole grid of this variant:", "",
                  dissertation_range_table(rows, v.speeds()), ""]
    matched = matched_table(rows, v.speeds(), {m: v.frequencies(m) for m in MODELS})
    if matched:
        lines += ["At the same stride frequency (the grid points both backs computed, both feasible), and whether "
                  "each back's best gait sits at an edge of its stride-frequency range (where the true optimum may "
                  "lie beyond it):", "", matched, ""]
    lines.append(answer(name, rows, v.speeds()))
    return "\n".join(lines)


def ratio_table(rows: list[dict], speeds) -> str:
    rat = ratios(rows, speeds)
    bounded = best_by_speed(rows, IMPULSE_LIMIT)
    rat_b = ratios(rows, speeds, IMPULSE_LIMIT)
    table = []
    for s in speeds:
        rr = impulse_limited_cot(rows, "rigid", s)
        aa = impulse_limited_cot(rows, "articulated", s)
        lim = (aa[1] / rr[1]) if (rr and aa and rr[1] > 0) else math.nan
        br, ba = bounded.get(("rigid", s)), bounded.get(("articulated", s))
        cot_r = _f(br["cost_of_transport"], ".4f") if br else "–"
        cot_a = _f(ba["cost_of_transport"], ".4f") if ba else "–"
        table.append([_f(s, "g"), _f(rat.get(s, math.nan), ".2f"), cot_r, cot_a, _f(rat_b.get(s, math.nan), ".2f"),
                      _f(rr[1], ".4f") if rr else "–", _f(aa[1], ".4f") if aa else "–", _f(lim, ".2f")])
    return _table(["speed m/s", "articulated / rigid best CoT",
                   f"rigid best CoT, impulses ≤ {IMPULSE_LIMIT:g} N·s", f"articulated best CoT, impulses ≤ "
                   f"{IMPULSE_LIMIT:g} N·s", "ratio within the bound",
                   f"rigid CoT at {IMPULSE_LIMIT:g} N·s (dissertation's fit)",
                   f"articulated CoT at {IMPULSE_LIMIT:g} N·s (fit)", "ratio (fit)"], table)


def crossover(rat: dict[float, float]) -> float | None:
    """The speed where the articulated/rigid ratio first crosses 1 (linear between computed
    speeds)."""
    found = crossings(rat)
    return found[0] if found else None


def crossings(rat: dict[float, float]) -> list[float]:
    """Every speed where the ratio crosses 1 (linear between computed speeds)."""
    items = sorted(rat.items())
    return [s0 + (1.0 - r0) * (s1 - s0) / (r1 - r0)
            for (s0, r0), (s1, r1) in zip(items, items[1:], strict=False) if (r0 - 1.0) * (r1 - 1.0) < 0]


def answer(name: str, rows: list[dict], speeds) -> str:
    rat = ratios(rows, speeds)
    if not rat:
        return (f"**Answer under `{name}`:** not yet — no speed has a feasible gait of both models in the stored "
                "points.")
    cheaper = [s for s, r in rat.items() if r < 1.0]
    lo, hi = min(rat.values()), max(rat.values())
    cross = crossings(rat)
    text = (f"**Answer under `{name}`:** at the {len(rat)} speed(s) where both models have a feasible gait, the "
            f"articulated back's best cost of transport is {_f(lo, '.2f')}–{_f(hi, '.2f')} times the rigid back's; "
            f"the spine is cheaper at {len(cheaper)} of them"
            + (f" ({', '.join(_f(s, 'g') for s in cheaper)} m/s)" if cheaper else "") + ". ")
    if len(cross) == 1:
        text += f"The ratio crosses 1 near {_f(cross[0], '.2f')} m/s. "
    elif cross:
        text += (f"The ratio crosses 1 {len(cross)} times (near {', '.join(_f(c, '.2f') for c in cross)} m/s): it "
                 "is not a smooth function of speed, so no crossover speed can be read from it. ")
    else:
        text += "The ratio does not cross 1 within the speeds computed. "
    bounded = ratios(rows, speeds, IMPULSE_LIMIT)
    if bounded:
        cheaper_b = [s for s, r in bounded.items() if r < 1.0]
        text += (f"Among the stored gaits whose foot impulses stay within {IMPULSE_LIMIT:g} N·s, the ratio is "
                 f"{_f(min(bounded.values()), '.2f')}–{_f(max(bounded.values()), '.2f')} at {len(bounded)} speed(s), "
                 f"the spine cheaper at {len(cheaper_b)}. ")
    missing = [s for s in speeds if s not in rat]
    if missing:
        text += (f"No comparison yet at {', '.join(_f(s, 'g') for s in missing)} m/s (a model without a feasible "
                 "gait there in the stored points).")
    return text


def mechanism(all_rows: dict[str, list[dict]]) -> str:
    """Numbers that show what differs between variants at each model's best gaits: the mean
    share of the work done by the transitions (impulses) and by the stances, the stance
    fraction, the mid-flight joint impulse."""
    table = []
    for name, rows in all_rows.items():
        best = best_by_speed(rows)
        for m in MODELS:
            bs = [b for (mm, _), b in best.items() if mm == m]
            if not bs:
                continue
            cot = np.mean([b["cost_of_transport"] for b in bs])
            stance = np.mean([b["stance_fraction"] for b in bs])
            stance_t = np.mean([stance_ms(b) for b in bs])
            mid = np.nanmean([b["midflight_joint_impulse"] for b in bs])
            imp = np.mean([abs(b["max_vertical_impulse"]) for b in bs])
            ratio = [b.get("actuator_work", math.nan) / b["kinetic_energy_work"] for b in bs
                     if b.get("kinetic_energy_work") and math.isfinite(b.get("actuator_work", math.nan))]
            cancel = float(np.mean(ratio)) if ratio else math.nan
            ground = [b["ground_positive_work"] / b["joint_work"] for b in bs
                      if b.get("joint_work") and math.isfinite(b.get("ground_positive_work", math.nan))]
            ground_share = float(np.mean(ground)) if ground else math.nan
            through = [b["absolute_power_work"] / b["actuator_work"] for b in bs
                       if b.get("actuator_work") and math.isfinite(b.get("absolute_power_work") or math.nan)]
            reversal = float(np.mean(through)) if through else math.nan
            parts = defaultdict(int)
            for b in bs:
                parts[b["dominant_part"]] += 1
            dom = ", ".join(f"{k} ×{n}" for k, n in sorted(parts.items(), key=lambda kv: -kv[1]))
            table.append([name, m, str(len(bs)), _f(cot, ".4f"), _f(stance, ".2f"), _f(stance_t, ".1f"),
                          _f(imp, ".1f"), _f(mid, ".2f"), dom, _f(cancel, ".1f"), _f(ground_share, ".1f"),
                          _f(reversal, ".1f")])
    return _table(["variant", "model", "speeds with a gait", "mean best CoT", "mean stance fraction",
                   "mean stance ms", "mean max vertical impulse N·s", "mean mid-flight joint impulse N·m·s",
                   "largest work share (count over speeds)", "mean actuator work / eq. 3.11 work",
                   "mean ground's positive work / joints' work",
                   "mean absolute power / actuator work"], table)


def actuator_split(all_rows: dict[str, list[dict]]) -> str:
    """Per variant measured by the absolute power, model and speed: the best gait's stride
    frequency, CoT and absolute power per stride, and the shares of it spent by the hips, the
    knees, the spine and the ground's charged positive work (summary columns
    ``absolute_power_*``); "" when no such variant has rows."""
    table = []
    for name, rows in all_rows.items():
        cost = VARIANTS[name].formulation.cost
        if not rows or cost not in ("absolute_power", "absolute_power_ankle"):
            continue
        best = best_by_speed(rows)
        for m in MODELS:
            for sp in VARIANTS[name].speeds():
                b = best.get((m, sp))
                if b is None:
                    continue
                keys = ["absolute_power_hips", "absolute_power_knees", "absolute_power_spine"]
                if cost == "absolute_power":  # the ankle netted into the ground's work
                    total, keys = b.get("absolute_power_work"), keys + [None, "absolute_power_ground"]
                else:
                    total, keys = b.get("absolute_power_ankle_work"), keys + ["ankle_abs_work", "foot_push_work"]
                cells = [b.get(k) if k else 0.0 for k in keys]
                if total is None or not math.isfinite(total) or total <= 0 or any(
                        c is None or not math.isfinite(c) for c in cells):
                    continue
                table.append([f"`{name}`", m, _f(sp, "g"), _f(b["stride_frequency"], "g"),
                              _f(b["cost_of_transport"], ".4f"), _f(total, ".1f")]
                             + [_f(100 * c / total, ".0f") if k else "(in ground)" for c, k in zip(cells, keys,
                                                                                                 strict=True)])
    if not table:
        return ""
    return _table(["variant", "model", "speed m/s", "SF 1/s", "best CoT", "the variant's measure J per stride",
                   "hips %", "knees %", "spine %", "ankle %", "ground %"], table)


def _back_ratio(best: dict, speed: float) -> float:
    """Articulated/rigid ratio of the best CoT at ``speed`` in a :func:`best_by_speed` dict."""
    a, r = best.get(("articulated", speed)), best.get(("rigid", speed))
    return a["cost_of_transport"] / r["cost_of_transport"] if a and r else math.nan


def option_section(all_rows: dict[str, list[dict]]) -> str:
    """Each variant with a ``baseline`` against it at the grid points both computed: per model,
    the points feasible in both, the median and range of the CoT ratio variant / baseline over
    them, and the mean stance fraction and largest vertical impulse of both at those points;
    then per speed the articulated/rigid ratio of the best CoT over those points under each."""
    table, ratios = [], []
    for name, v in VARIANTS.items():
        if v.baseline is None or not all_rows.get(name) or not all_rows.get(v.baseline):
            continue
        def key(r):
            return r["model"], round(r["speed"], 6), round(r["stride_frequency"], 6)

        base_rows = all_rows[v.baseline]
        if VARIANTS[v.baseline].formulation.cost != v.formulation.cost:
            # another measure than the baseline's: the baseline's gaits measured the variant's way
            # (their summary column), so that the ratio is the re-optimisation's, not the measure's
            column = MEASURE_COLUMN[v.formulation.cost]
            base_rows = [dict(b, cost_of_transport=other_cot(b, column)) for b in base_rows]
        base = {key(r): r for r in base_rows}
        pairs = [(r, base[key(r)]) for r in all_rows[name] if key(r) in base]
        for m in MODELS:
            both = [(a, b) for a, b in pairs if a["model"] == m and a["feasible"] and b["feasible"]
                    and a["cost_of_transport"] > 0 and b["cost_of_transport"] > 0]
            only = sum(1 for a, b in pairs if a["model"] == m and a["feasible"] and not b["feasible"])
            lost = sum(1 for a, b in pairs if a["model"] == m and b["feasible"] and not a["feasible"])
            if not both:
                continue
            rr = np.array([a["cost_of_transport"] / b["cost_of_transport"] for a, b in both])
            q1, q3 = np.percentile(rr, [25, 75])
            table.append([f"`{name}`", m, f"{len(both)} (+{only}, −{lost})", _f(float(np.median(rr)), ".2f"),
                          f"{_f(float(q1), '.2f')}–{_f(float(q3), '.2f')}",
                          f"{_f(float(rr.min()), '.2f')}–{_f(float(rr.max()), '.2f')}",
                          str(int(np.sum(np.abs(rr - 1.0) <= 0.1))),
                          f"{_f(float(np.mean([a['stance_fraction'] for a, _ in both])), '.2f')} / "
                          f"{_f(float(np.mean([b['stance_fraction'] for _, b in both])), '.2f')}",
                          f"{_f(float(np.mean([abs(a['max_vertical_impulse']) for a, _ in both])), '.1f')} / "
                          f"{_f(float(np.mean([abs(b['max_vertical_impulse']) for _, b in both])), '.1f')}"])
        same = [(a, b) for a, b in pairs if a["feasible"] and b["feasible"]]  # the points feasible in both
        on = [a for a, _ in same]
        off = [b for _, b in same]
        bo, bb = best_by_speed(on), best_by_speed(off)
        cells = []
        for sp in sorted({r["speed"] for r in on}):
            cells.append(f"{_f(sp, 'g')}: {_f(_back_ratio(bo, sp), '.2f')} ({_f(_back_ratio(bb, sp), '.2f')})")
        ratios.append(f"- `{name}` against `{v.baseline}`: " + "; ".join(cells) + " m/s")
    if not table:
        return "Not computed yet (no variant with a baseline has stored points)."
    return (_table(["variant", "model", "points feasible in both (+ only in the variant, − only in the baseline)",
                    "median CoT variant / baseline", "middle half", "range", "within 10 %",
                    "mean stance fraction (variant / baseline)",
                    "mean max vertical impulse N·s (variant / baseline)"], table)
            + "\n\nArticulated/rigid ratio of the best CoT per speed over the points feasible in both, under the "
              "variant (and under its baseline):\n\n" + "\n".join(ratios)
            + "\n\nA variant measured by another cost than its baseline's (`absolute_power` against `common_grid`, "
              "`absolute_power_ankle` against `absolute_power`) "
              "is compared with the baseline's gaits measured its way (the baseline's summary column of that "
              "measure): its ratios are what re-optimising under the measure changed, not the change of measure.")


def render(root: str | Path = ".") -> str:
    all_rows = {name: read_summary(name, root) for name in VARIANTS}
    lines = ["# The study: does the spine make bounding cheaper?", "",
             "Generated by `pinospine study report` from `docs/study/<variant>.csv` (one row per stored point, "
             "written by `pinospine study run VARIANT`). Every number below is computed from those files; the "
             "gaits themselves are in `docs/study/<variant>.jsonl.gz` (`pinospine import` loads them into a "
             "results database for re-checking, plotting or playback).", "",
             f"Grid: speeds {', '.join(_f(s, 'g') for s in PAPER_SPEEDS)} m/s; stride frequencies "
             f"{_f(PAPER_FREQUENCIES['rigid'][0], 'g')}–{_f(PAPER_FREQUENCIES['rigid'][-1], 'g')} /s (rigid) and "
             f"{_f(PAPER_FREQUENCIES['articulated'][0], 'g')}–{_f(PAPER_FREQUENCIES['articulated'][-1], 'g')} /s "
             "(articulated). Per point: the `standard` ladder (a quick search, then a standard one with the next "
             "annealer seed while infeasible; a constructive seed on the last rung of a point with no feasible "
             "neighbour; neighbours' gaits as seeds in both directions; one retry after a neighbour becomes "
             "feasible).", ""]
    # a pass's label adds "+refine" to the search's; a variant searched with the refinement
    # already has one "+refine" from its searches
    def passed(name, r):
        return str(r.get("budget", "")).count("+refine") > (1 if VARIANTS[name].refine else 0)

    refined = sum(1 for name, rows in all_rows.items() for r in rows if passed(name, r))
    searched = [name for name, v in VARIANTS.items() if v.refine and all_rows[name]]
    if searched:
        lines += ["Every search of " + ", ".join(f"`{n}`" for n in searched) + " ended with the local refinement "
                  "(SLSQP on the CoT under every feasibility check; docs/search.md, \"Local refinement\").", ""]
    if refined:
        lines += [f"{refined} stored points were then refined locally by `pinospine study refine VARIANT` (from the "
                  "point's own gait and, with `--neighbours`, its feasible neighbours'); a refined gait replaced the "
                  "stored one only when feasible and cheaper.", ""]
    lines += ["## Status", ""]
    st = []
    for name, v in VARIANTS.items():
        rows = all_rows[name]
        exists = paths(name, root)["csv"].exists()
        cells = []
        for m in MODELS:
            k, n = coverage(rows, m)
            total = len(v.speeds()) * len(v.frequencies(m))
            cells.append(f"{n}/{total} stored, {k} feasible")
        # the search time and evaluations of this variant's own points (an `extends` variant's
        # imported points are the extended variant's work)
        own = rows if v.extends is None else not_extended(rows, all_rows.get(v.extends, []))
        core = sum(r["wall_time"] for r in own if math.isfinite(r.get("wall_time", math.nan))) / 3600.0
        evals = sum(r["evaluations"] for r in own if math.isfinite(r.get("evaluations", math.nan)))
        st.append([f"`{name}`", "yes" if exists else "not run yet"] + cells
                  + [_f(core, ".2f") if rows else "–", f"{evals:.0f}" if rows else "–"])
    lines.append(_table(["variant", "computed", "rigid", "articulated", "search time (core-hours)",
                         "gait evaluations"], st))
    lines += ["", "## Results by variant", ""]
    for name in VARIANTS:
        if all_rows[name]:
            lines += [variant_section(name, all_rows[name]), ""]
        else:
            lines += [f"### `{name}` — {VARIANTS[name].purpose}", "", "Not computed yet.", ""]
    lines += ["## What differs between the variants", "", mechanism({k: r for k, r in all_rows.items() if r}), ""]
    split = actuator_split(all_rows)
    if split:
        lines += ["Where the absolute power goes at each back's best gaits, in the variants measured by it (the "
                  "hips' and knees' impulses and stance torques, the spine's impulses, the ankle impulses' absolute "
                  "work where the ankle is an actuator of its own (`absolute_power_ankle*`; under `absolute_power` "
                  "it is netted into the ground's), and the ground's positive work at the push-offs, charged to the "
                  "legs: the foot force's alone under `absolute_power_ankle*`, foot force and ankle netted under "
                  "`absolute_power*`; shares of the variant's measure):", "",
                  split, ""]
    ledger = mechanism_section(root)
    if ledger:
        lines += ["## The ground ledger: where the absolute power goes, transition by transition", "",
                  "Each back's cheapest gait at each speed (`best`) and both backs at "
                  f"{SHARED_FREQUENCY:g} strides/s (`shared`, the same vertical impulse per stride), evaluated "
                  "again from their stored documents (`pinospine study mechanism`; `pinospine.study_mechanism`). "
                  "The ground's dissipated work is its negative work at the transitions, lost; its charged work is "
                  "its positive work there, paid by the legs' actuators; with the joint impulses' absolute power "
                  "and the stance hips' (the rest) they make the absolute power. Per stance transition: the "
                  "kinetic-energy change of the leg segments, of the torso (both halves for the articulated back) "
                  "and the ground's work (foot force and ankle impulse). The last column checks the ledger against "
                  "a law: a periodic stride whose flights feel gravity only receives from the ground a vertical "
                  "impulse of its weight times its period.", "",
                  ledger, ""]
    lines += ["## Each option against its baseline at the same points", "",
              "Each variant that changes one modelling choice of another (its baseline, both searched from scratch "
              "with the same pipeline) compared with it at the grid points both computed. `default_paper` changes "
              "none: against `default_searched` it is the same computation made again (its sweep took the points "
              "in another order, so its searches started from other neighbours' gaits), and its row measures how "
              "far a stored result still moves.", "",
              option_section(all_rows), ""]
    lines += ["## Every search of the actuator-work formulation pooled", "",
              "The variants of the actuator-work formulation (the default until 2026-12-22: each joint impulse "
              "booked at its net work) are independent searches of the same problem (other "
              "starts, other orders of neighbours' seeds, other budgets); each stored gait is a complete, "
              "re-checkable stride, so at each point the cheapest of them is the best gait the project knows "
              "and the disagreement between them is the search noise left in any one variant.", "",
              pooled_section(all_rows), ""]
    lines += ["## Every search of the absolute power (ankle netted with the foot force) pooled", "",
              "The same pooling over the variants measured by the absolute power with the ankle impulse's work "
              "netted against the foot force's as the ground's (`cost=\"absolute_power\"`, the default for a few "
              "hours of 2026-12-22): "
              "`absolute_power` (every `common_grid` gait refined under it, both backs over 0.9–6.0 strides/s) and "
              "`absolute_power_paper` (the dissertation's grid searched from scratch with the paper preset; the "
              "rigid back only up to 3.0 strides/s there). Where the two disagree, the least is the best gait "
              "known and the disagreement is how far either one alone is from it.", "",
              pooled_section(all_rows, ABSOLUTE_POWER), ""]
    lines += ["## Every search of the default formulation (the absolute power with the ankle actuated) pooled", "",
              "The same pooling over the variants of the default since 2026-12-22, afternoon "
              "(`cost=\"absolute_power_ankle\"`: the ankle impulse an actuator of its own, the foot force's push "
              "charged apart): "
              + ", ".join(f"`{n}`" for n, v in VARIANTS.items() if v.formulation == ABSOLUTE_POWER_ANKLE) + ".", "",
              pooled_section(all_rows, ABSOLUTE_POWER_ANKLE), ""]
    lines += ["## What the local refinement changed", "",
              "The annealed gaits of each point, refined locally (SLSQP on the CoT under every feasibility check; "
              "docs/search.md, \"Local refinement\"); the ratio compares the refined gait's CoT with the annealed "
              "one it started from (feasible before and after). Variants computed from another variant's gaits "
              "(`" + "`, `".join(n for n, v in VARIANTS.items() if v.source) + "`) are left out: their starts were "
              "measured under the other variant's cost.", "",
              refinement_section(root), ""]
    conv = [n for n in VARIANTS if (Path(root) / "docs" / "study" / f"convergence-{n}.csv").exists()]
    conv = conv or ["default"]
    for name in conv:
        lines += [f"## Convergence in search effort (`{name}`)", "",
                  "Six points per model spread over the grid (for a variant on `common_grid`'s stride frequencies, "
                  "one or two more per model where the absolute power's cheapest gaits lie: rigid 3.9 and "
                  "articulated 1.5 strides/s at 6 and 7.5 m/s), each searched at the quick, standard and paper budgets "
                  "with three annealer seeds from the same starts (`pinospine study convergence`; `+refine`: the "
                  "search ends with the local refinement, `pinospine study convergence --refine`). Each cell: the "
                  "least feasible CoT over the seeds, how many seeds found a feasible gait, the spread of their CoT "
                  "(max - min, relative to the least), how many seeds came within 1 % of the least CoT any search "
                  "found at the point, and the median evaluations and wall time per search (2 workers on 2 cores, "
                  "other work running beside them: times are indicative).", "",
                  convergence_section(root, name), ""]
    return "\n".join(lines) + "\n"


def write_figures(root: str | Path = ".") -> list[Path]:
    """The study's figures as PNG in ``docs/study/figures/`` (from the CSV summaries):
    per computed variant and model, CoT and the largest vertical impulse against stride
    frequency; and the best CoT against speed for every variant."""
    import matplotlib.pyplot as plt

    from .sweep_figures import (
        plot_best_cot_against_speed,
        plot_cot_against_stride_frequency,
        plot_vertical_impulse_against_stride_frequency,
    )

    folder = Path(root) / "docs" / "study" / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    all_rows = {name: read_summary(name, root) for name in VARIANTS}
    for name, rows in all_rows.items():
        if not rows:
            continue
        for m in MODELS:
            for kind, fn in (("cot", plot_cot_against_stride_frequency),
                             ("impulse", plot_vertical_impulse_against_stride_frequency)):
                fig = fn(rows, m, title=f"{m}, {name}: " + ("cost of transport" if kind == "cot"
                                                           else "largest vertical impulse"))
                path = folder / f"{name}-{m}-{kind}.png"
                fig.savefig(path, dpi=110)
                plt.close(fig)
                out.append(path)
    computed = {k: v for k, v in all_rows.items() if v}
    if computed:
        fig = plot_best_cot_against_speed(computed)
        path = folder / "best-cot-against-speed.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        out.append(path)
    return out


def figure_links(root: str | Path = ".") -> str:
    folder = Path(root) / "docs" / "study" / "figures"
    if not folder.exists():
        return ""
    lines = []
    if (folder / "best-cot-against-speed.png").exists():
        lines.append("![best cost of transport against speed](study/figures/best-cot-against-speed.png)")
    for name in VARIANTS:
        for m in MODELS:
            for kind in ("cot", "impulse"):
                f = folder / f"{name}-{m}-{kind}.png"
                if f.exists():
                    lines.append(f"![{m}, {name}, {kind}](study/figures/{f.name})")
    return "\n\n".join(lines)


def write_report(root: str | Path = ".") -> Path:
    path = Path(root) / "docs" / "study.md"
    write_figures(root)
    text = render(root)
    links = figure_links(root)
    if links:
        text += "\n## Figures\n\n" + links + "\n"
    interp = Path(root) / "docs" / "study-notes.md"
    if interp.exists():  # the hand-written reading of the generated numbers, appended as it is
        text += "\n" + interp.read_text()
    path.write_text(text)
    return path


__all__ = ["answer", "best_by_speed", "coverage", "crossover", "impulse_limited_cot", "ratios", "render",
           "write_report"]
