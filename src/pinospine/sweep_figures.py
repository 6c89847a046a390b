"""Figures of sweep results: cost of transport and impulses against stride frequency, and the
best cost of transport against speed for both backs (the dissertation's Chapter 4 quantities).

Every function takes summary rows — dicts with ``model``, ``speed``, ``stride_frequency``,
``feasible``, ``cost_of_transport``, ``max_vertical_impulse`` (the store's rows or the study's
CSV rows) — and returns a matplotlib ``Figure``, so users can restyle it. Only feasible
points are drawn.
"""

from __future__ import annotations

import math
from collections import defaultdict

from .constraints import IMPULSE_LIMIT
from .plots import _figure

MODELS = ("rigid", "articulated")


def _feasible(rows, model=None):
    return [r for r in rows if r["feasible"] and (model is None or r["model"] == model)
            and r.get("cost_of_transport") is not None and math.isfinite(float(r["cost_of_transport"]))]


def _by_speed(rows):
    out = defaultdict(list)
    for r in rows:
        out[float(r["speed"])].append(r)
    for v in out.values():
        v.sort(key=lambda r: float(r["stride_frequency"]))
    return dict(sorted(out.items()))


def plot_cot_against_stride_frequency(rows, model: str, title: str = ""):
    """Cost of transport against stride frequency, one curve per speed; each speed's least-CoT
    point ringed."""
    fig, ax = _figure(figsize=(7, 4.2))
    for speed, rs in _by_speed(_feasible(rows, model)).items():
        sf = [float(r["stride_frequency"]) for r in rs]
        cot = [float(r["cost_of_transport"]) for r in rs]
        (line,) = ax.plot(sf, cot, "o-", ms=4, label=f"{speed:g} m/s")
        i = min(range(len(cot)), key=cot.__getitem__)
        ax.plot([sf[i]], [cot[i]], "o", ms=10, mfc="none", color=line.get_color())
    ax.set_xlabel("stride frequency (1/s)")
    ax.set_ylabel("cost of transport (-)")
    ax.set_title(title or f"{model}: cost of transport (feasible gaits; ringed: least per speed)")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    return fig


def plot_vertical_impulse_against_stride_frequency(rows, model: str, title: str = ""):
    """Largest vertical foot impulse against stride frequency per speed, the 50 N*s bound of
    §3.1.8.1 as a line, each speed's least-CoT point ringed."""
    fig, ax = _figure(figsize=(7, 4.2))
    for speed, rs in _by_speed(_feasible(rows, model)).items():
        sf = [float(r["stride_frequency"]) for r in rs]
        imp = [abs(float(r["max_vertical_impulse"])) for r in rs]
        cot = [float(r["cost_of_transport"]) for r in rs]
        (line,) = ax.plot(sf, imp, "o-", ms=4, label=f"{speed:g} m/s")
        i = min(range(len(cot)), key=cot.__getitem__)
        ax.plot([sf[i]], [imp[i]], "o", ms=10, mfc="none", color=line.get_color())
    ax.axhline(IMPULSE_LIMIT, color="k", ls="--", lw=1, label=f"{IMPULSE_LIMIT:g} N·s (§3.1.8.1)")
    ax.set_xlabel("stride frequency (1/s)")
    ax.set_ylabel("largest vertical foot impulse (N·s)")
    ax.set_title(title or f"{model}: largest vertical impulse (ringed: least CoT per speed)")
    ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    return fig


def plot_best_cot_against_speed(variants: dict[str, list[dict]], title: str = ""):
    """Best (least) feasible cost of transport against speed, both models, one line style per
    formulation variant (``{variant name: rows}``); non-physical variants say so in the legend
    when their rows carry ``physical = 0``."""
    fig, ax = _figure(figsize=(7, 4.2))
    styles = ["-", "--", ":", "-.", (0, (5, 1))]
    colours = {"rigid": "tab:blue", "articulated": "tab:red"}
    for k, (name, rows) in enumerate(variants.items()):
        nonphys = any(str(r.get("physical", 1)) in ("0", "0.0", "False") for r in rows)
        for model in MODELS:
            best = {}
            for r in _feasible(rows, model):
                s = float(r["speed"])
                if s not in best or float(r["cost_of_transport"]) < best[s]:
                    best[s] = float(r["cost_of_transport"])
            if not best:
                continue
            sp = sorted(best)
            ax.plot(sp, [best[s] for s in sp], marker="o", ms=4, ls=styles[k % len(styles)], color=colours[model],
                    label=f"{model}, {name}{' (NON-PHYSICAL)' if nonphys else ''}")
    ax.set_xlabel("speed (m/s)")
    ax.set_ylabel("best cost of transport (-)")
    ax.set_title(title or "best cost of transport against speed")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


__all__ = ["plot_best_cot_against_speed", "plot_cot_against_stride_frequency",
           "plot_vertical_impulse_against_stride_frequency"]
