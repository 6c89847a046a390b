"""Each back's best gait per speed against the stride-frequency ranges it was searched over: the
least-CoT row per model and speed, the articulated/rigid ratio of those, that ratio on the
dissertation's own ranges of each back, and the two backs compared at the stride frequencies
they share (tables of ``docs/study.md``, :mod:`pinospine.study_report`). Costs of transport
are dimensionless, speeds m/s, stride frequencies 1/s, impulses N*s.
"""

from __future__ import annotations

import math

import numpy as np

from .markdown_tables import _f, _table
from .sweep import PAPER_FREQUENCIES

MODELS = ("rigid", "articulated")


def on_dissertation_range(model: str, stride_frequency: float) -> bool:
    """Whether ``stride_frequency`` (1/s) is one of the dissertation's own for ``model``
    (:data:`pinospine.sweep.PAPER_FREQUENCIES`; matched to 1e-6, as the store keys them)."""
    return any(abs(stride_frequency - f) < 1e-6 for f in PAPER_FREQUENCIES.get(model, ()))


def best_by_speed(rows: list[dict], impulse_limit: float | None = None) -> dict[tuple[str, float], dict]:
    """``{(model, speed): the feasible row of least CoT}`` (with ``impulse_limit``: among the
    rows whose largest vertical impulse is within it, N*s)."""
    out = {}
    for r in rows:
        if not r["feasible"] or not math.isfinite(r["cost_of_transport"]):
            continue
        if impulse_limit is not None and not abs(r["max_vertical_impulse"]) <= impulse_limit:
            continue
        k = (r["model"], r["speed"])
        if k not in out or r["cost_of_transport"] < out[k]["cost_of_transport"]:
            out[k] = r
    return out


def ratios(rows: list[dict], speeds, impulse_limit: float | None = None) -> dict[float, float]:
    best = best_by_speed(rows, impulse_limit)
    out = {}
    for s in speeds:
        r, a = best.get(("rigid", s)), best.get(("articulated", s))
        if r is not None and a is not None:
            out[s] = a["cost_of_transport"] / r["cost_of_transport"]
    return out


def dissertation_range_table(rows: list[dict], speeds) -> str:
    """Per speed, each back's best CoT and its stride frequency among the stored points on the
    dissertation's own stride frequencies of that back (:data:`PAPER_FREQUENCIES`), their ratio,
    and the ratio over every stored point: how much of the answer the added stride frequencies
    make."""
    inside = [r for r in rows if on_dissertation_range(r["model"], r["stride_frequency"])]
    best_in, rat_in, rat_all = best_by_speed(inside), ratios(inside, speeds), ratios(rows, speeds)
    table = []
    for sp in speeds:
        cells = [_f(sp, "g")]
        for m in MODELS:
            b = best_in.get((m, sp))
            cells.append(f"{_f(b['cost_of_transport'], '.4f')} ({_f(b['stride_frequency'], 'g')})" if b else "–")
        cells += [_f(rat_in.get(sp, math.nan), ".2f"), _f(rat_all.get(sp, math.nan), ".2f")]
        table.append(cells)
    return _table(["speed m/s"] + [f"{m} best CoT (SF 1/s) on the dissertation's range" for m in MODELS]
                  + ["articulated / rigid there", "articulated / rigid on the whole grid"], table)


def matched_table(rows: list[dict], speeds, frequencies: dict[str, tuple]) -> str:
    """Per speed, the articulated/rigid CoT ratio at every stride frequency both models have a
    feasible stored gait at (how many, at how many the spine is cheaper, median and range), and
    whether each model's best gait of the speed is at the lowest or highest stride frequency of
    its grid. Empty when the two grids share no stride frequency."""
    shared = {round(f, 6) for f in frequencies["rigid"]} & {round(f, 6) for f in frequencies["articulated"]}
    if not shared:
        return ""
    feas = {(r["model"], r["speed"], round(r["stride_frequency"], 6)): r for r in rows
            if r["feasible"] and math.isfinite(r["cost_of_transport"]) and r["cost_of_transport"] > 0}
    best = best_by_speed(rows)

    def edge(m, sp):
        b = best.get((m, sp))
        if b is None:
            return "–"
        f = round(b["stride_frequency"], 6)
        lo, hi = round(min(frequencies[m]), 6), round(max(frequencies[m]), 6)
        return f"{_f(f, 'g')} (top)" if f == hi else f"{_f(f, 'g')} (bottom)" if f == lo else f"{_f(f, 'g')}"

    table = []
    for sp in speeds:
        rr = [feas[("articulated", sp, f)]["cost_of_transport"] / feas[("rigid", sp, f)]["cost_of_transport"]
              for f in sorted(shared) if ("articulated", sp, f) in feas and ("rigid", sp, f) in feas]
        table.append([_f(sp, "g"), str(len(rr)), str(sum(1 for x in rr if x < 1.0)),
                      _f(float(np.median(rr)), ".2f") if rr else "–",
                      f"{_f(min(rr), '.2f')}–{_f(max(rr), '.2f')}" if rr else "–", edge("rigid", sp),
                      edge("articulated", sp)])
    return _table(["speed m/s", "shared stride frequencies, both feasible", "spine cheaper at",
                   "median articulated / rigid CoT", "range", "rigid best at SF 1/s", "articulated best at SF 1/s"],
                  table)


__all__ = ["MODELS", "best_by_speed", "dissertation_range_table", "matched_table", "on_dissertation_range",
           "ratios"]
