"""The analysis report's figures drawn from results-store rows (docs/report.md).

Every function takes the rows of :meth:`pinospine.store.ResultStore.points` (dicts with the
summary columns, and the ``gait`` JSON column where a figure reads the gait documents) of one
formulation, and returns a matplotlib ``Figure`` so that users can restyle it. Only the final
(``optimisation``) stage of each point is drawn. A point is drawn when its stride is complete:
feasible gaits with filled markers joined by a line, infeasible ones with hollow markers, so a
store of two quick points still shows them. The colour of a speed is the same in every figure
of one set of rows (:func:`speed_colours`). Rows of a non-physical formulation (``physical``
0) put NON-PHYSICAL in the title.

The numbers behind the figures — the least cost of transport per speed, the CoT read where
the fitted largest vertical impulse reaches 50 N·s, the articulated/rigid ratio and its
crossings of 1 — are those of ``docs/study.md`` (:mod:`pinospine.study_report`).

The backs are compared in pairs (:func:`back_pair`): each rigid-back model with its
spine-jointed counterpart — ``rigid`` with ``articulated``, a derived robot ``X`` with
``X_spine`` (:mod:`pinospine.robots`) — one comparison per pair the rows hold.
"""

from __future__ import annotations

import json
import math

import numpy as np

from .constraints import IMPULSE_LIMIT
from .plots import BACK_COLOURS, TRANSITION_NAMES, _figure
from .robots import SPINE_SUFFIX
from .store import STAGES
from .study_report import best_by_speed, crossings, impulse_limited_cot

MODELS = ("rigid", "articulated")  # the built-in pair of backs
WORK_PARTS = ("41a", "1a1b", "1b2", "2", "23", "34", "4")  # the order of the dissertation's charts
PART_NAMES = {"41a": "41a rear lift-off", "1a1b": "1a1b mid-flight", "1b2": "1b2 front touchdown",
              "2": "2 front stance", "23": "23 front lift-off", "34": "34 rear touchdown", "4": "4 rear stance"}
TRANSITION_MARKERS = {"1b2": "o", "23": "s", "34": "^", "41a": "v", "1a1b": "D"}
JOINT_NAMES = {"hip_rear": "haunch (hip_rear)", "hip_front": "shoulder (hip_front)", "spine": "spine"}
MODEL_COLOURS = dict(BACK_COLOURS)  # the built-in models; a derived one takes its back's (model_colour)


# ----------------------------------------------------------------------------- pairs of backs
def has_spine(model: str) -> bool:
    """Whether a model's name is a spine-jointed back's: ``articulated``, or ``X_spine``."""
    return model == "articulated" or model.endswith(SPINE_SUFFIX)


def back_pair(model: str) -> tuple[str, str]:
    """``(rigid-back model, its spine counterpart)`` of a model's name: ``rigid`` ↔
    ``articulated``, ``X`` ↔ ``X_spine`` (the derived robots' names, docs/robots.md; a URDF
    model named that way pairs the same way)."""
    if model in MODELS:
        return MODELS
    if model.endswith(SPINE_SUFFIX) and len(model) > len(SPINE_SUFFIX):
        return model[:-len(SPINE_SUFFIX)], model
    return model, model + SPINE_SUFFIX


def _model_key(model: str) -> tuple:
    pair = back_pair(model)
    return pair != MODELS, pair[0], has_spine(model)


def models_of(rows) -> list[str]:
    """The models of the final-stage rows: the built-in pair first, then each pair (rigid back
    before spine) in order of name."""
    return sorted({r["model"] for r in final_rows(rows)}, key=_model_key)


def back_pairs(rows) -> list[tuple[str, str]]:
    """Every pair of backs (:func:`back_pair`) of which the final-stage rows hold at least one
    model, in the order of :func:`models_of`."""
    out: list[tuple[str, str]] = []
    for m in models_of(rows):
        if back_pair(m) not in out:
            out.append(back_pair(m))
    return out


def pair_suffix(pair: tuple[str, str]) -> str:
    """The file-name suffix of a pair's comparison figures: ``""`` for rigid/articulated,
    ``"_X"`` for the pair ``X``/``X_spine``."""
    return "" if tuple(pair) == MODELS else f"_{pair[0]}"


def model_colour(model: str) -> str:
    """Blue for a rigid back, red for a spine."""
    return MODEL_COLOURS.get(model) or BACK_COLOURS["articulated" if has_spine(model) else "rigid"]


# ----------------------------------------------------------------------------- the rows
def final_rows(rows, model: str | None = None) -> list[dict]:
    """The final-stage rows (of ``model``), ordered by speed and stride frequency."""
    out = [r for r in rows if r.get("stage", STAGES[-1]) == STAGES[-1] and (model is None or r["model"] == model)]
    return sorted(out, key=lambda r: (r["model"], float(r["speed"]), float(r["stride_frequency"])))


def _finite(v) -> bool:
    return v is not None and math.isfinite(float(v))


def drawable(rows, model: str | None = None) -> list[dict]:
    """Final-stage rows of complete strides with a finite cost of transport."""
    return [r for r in final_rows(rows, model) if r.get("complete", True) and _finite(r.get("cost_of_transport"))]


def _feasible(rows) -> list[dict]:
    return [r for r in rows if r["feasible"] and _finite(r.get("cost_of_transport"))
            and _finite(r.get("max_vertical_impulse"))]


def document(row) -> dict:
    """The gait document of a store row (its ``gait`` column, JSON text or already a dict)."""
    g = row["gait"]
    return json.loads(g) if isinstance(g, str) else g


def nonphysical(rows) -> bool:
    """Whether the rows were computed under a non-physical formulation (``physical`` 0)."""
    return any(str(r.get("physical", 1)) in ("0", "0.0", "False") for r in rows)


def speed_colours(speeds) -> dict[float, tuple]:
    """One colour per speed, slow (dark blue) to fast (yellow-green)."""
    import matplotlib

    sp = sorted({float(s) for s in speeds})
    cmap = matplotlib.colormaps["viridis"]
    return {s: cmap(0.05 + 0.8 * (i / (len(sp) - 1) if len(sp) > 1 else 0.0)) for i, s in enumerate(sp)}


def best(rows) -> dict[tuple[str, float], dict]:
    """``{(model, speed): the feasible final row of least cost of transport}``."""
    return best_by_speed(_feasible(final_rows(rows)))


def impulse_limited(rows, model: str, limit: float = IMPULSE_LIMIT) -> dict[float, tuple[float, float]]:
    """``{speed: (stride frequency, CoT)}`` where a straight-line fit of the largest vertical
    impulse against stride frequency reaches ``limit`` (N·s), the CoT read on a straight-line
    fit of the CoT there (the dissertation's §3.1.8.1 correction; speeds with fewer than 3
    feasible points or a crossing outside the computed stride frequencies are left out)."""
    feas = _feasible(final_rows(rows, model))
    out = {}
    for s in sorted({float(r["speed"]) for r in feas}):
        got = impulse_limited_cot(feas, model, s, limit)
        if got is not None:
            out[s] = got
    return out


def comparison(rows, pair: tuple[str, str] = MODELS) -> dict:
    """The two backs of ``pair`` (rigid back, spine: :func:`back_pair`) compared per speed:
    ``pair``, ``best`` ({(model, speed): row} of the pair's models), ``ratio`` and
    ``ratio_limited`` ({speed: spine / rigid back}, least CoT and impulse-limited CoT),
    ``limited`` ({model: {speed: (SF, CoT)}}), ``crossings`` and ``crossings_limited`` (speeds
    where the ratio crosses 1, linear between computed speeds)."""
    rigid, spine = pair = tuple(pair)
    b = {k: r for k, r in best(rows).items() if k[0] in pair}
    lim = {m: impulse_limited(rows, m) for m in pair}
    speeds = sorted({s for _, s in b})
    ratio = {s: b[spine, s]["cost_of_transport"] / b[rigid, s]["cost_of_transport"]
             for s in speeds if (rigid, s) in b and (spine, s) in b}
    ratio_l = {s: lim[spine][s][1] / lim[rigid][s][1] for s in sorted(lim[rigid])
               if s in lim[spine] and lim[rigid][s][1] > 0}
    return {"pair": pair, "best": b, "limited": lim, "ratio": ratio, "ratio_limited": ratio_l,
            "crossings": crossings(ratio), "crossings_limited": crossings(ratio_l)}


# ----------------------------------------------------------------------------- drawing helpers
def by_speed(rows) -> dict[float, list[dict]]:
    """``{speed: its rows}`` in order of speed."""
    out: dict[float, list[dict]] = {}
    for r in rows:
        out.setdefault(float(r["speed"]), []).append(r)
    return dict(sorted(out.items()))


def _curve(ax, rs, y, colour, label, marker="o", ms=5):
    """Feasible points joined and filled, infeasible ones hollow; one legend entry."""
    sf = np.array([float(r["stride_frequency"]) for r in rs])
    y = np.array(y, dtype=float)
    feas = np.array([bool(r["feasible"]) for r in rs])
    if feas.any():
        ax.plot(sf[feas], y[feas], "-", marker=marker, ms=ms, color=colour, label=label)
        label = None
    if (~feas).any():
        ax.plot(sf[~feas], y[~feas], ls="none", marker=marker, ms=ms, mfc="none", color=colour, label=label)


def least_cot(rs) -> dict | None:
    """The feasible row of least cost of transport among ``rs`` (None: none feasible)."""
    feas = [r for r in rs if r["feasible"]]
    return min(feas, key=lambda r: float(r["cost_of_transport"])) if feas else None


def _legends(ax, ring: str | None = "least CoT of its speed", extra=()):
    """One legend outside the axes on the right: the speeds, then what the marker fills (and
    the ring) mean."""
    from matplotlib.lines import Line2D

    handles, labels = ax.get_legend_handles_labels()
    style = [Line2D([], [], marker="o", color="0.3", ls="-", label="feasible"),
             Line2D([], [], marker="o", color="0.3", mfc="none", ls="none", label="infeasible (complete)")]
    if ring:
        style.append(Line2D([], [], marker="o", ms=11, mfc="none", color="k", ls="none", label=ring))
    style += list(extra)
    if handles:
        style.insert(0, Line2D([], [], ls="none", label=""))
    ax.legend(handles=handles + style, labels=labels + [h.get_label() for h in style], fontsize=7, loc="upper left",
              bbox_to_anchor=(1.02, 1.0), frameon=False, title="speed" if handles else None, title_fontsize=7)


def _auto_log(ax, span: float = 10.0) -> None:
    """A logarithmic y axis when the values drawn span more than a factor ``span`` (a few
    outliers then do not flatten the rest)."""
    ys = [y for line in ax.get_lines() for y in np.asarray(line.get_ydata(), dtype=float) if y > 0]
    if ys and max(ys) / min(ys) > span:
        ax.set_yscale("log")


def _title(fig, text: str, rows) -> None:
    if nonphysical(rows):
        text += " — NON-PHYSICAL (dissertation torque mapping)"
    fig.suptitle(text, fontsize=11)


def _empty(ax, what: str) -> None:
    ax.text(0.5, 0.5, what, ha="center", va="center", transform=ax.transAxes, fontsize=10, color="0.3")


# ----------------------------------------------------------------------------- per model
def plot_cot_and_work(rows, model: str, title: str = ""):
    """Cost of transport (-) and total work per stride (J, eq. 3.11) against stride frequency,
    one curve per speed; each speed's least-CoT feasible gait ringed."""
    rows = drawable(rows, model)
    colours = speed_colours(r["speed"] for r in rows)
    fig, (a0, a1) = _figure(1, 2, figsize=(11, 4.3))
    for speed, rs in by_speed(rows).items():
        c = colours[speed]
        _curve(a0, rs, [r["cost_of_transport"] for r in rs], c, f"{speed:g} m/s")
        _curve(a1, rs, [r["total_work"] for r in rs], c, f"{speed:g} m/s")
        lo = least_cot(rs)
        if lo is not None:
            for ax, key in ((a0, "cost_of_transport"), (a1, "total_work")):
                ax.plot([lo["stride_frequency"]], [lo[key]], "o", ms=11, mfc="none", color=c)
    for ax, lab in ((a0, "cost of transport (-)"), (a1, "total work per stride (J)")):
        _auto_log(ax)
        ax.set_xlabel("stride frequency (1/s)")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    if not rows:
        _empty(a0, f"no complete {model} gait stored")
    _legends(a1)
    _title(fig, title or f"{model}: cost of transport and work against stride frequency", rows)
    fig.tight_layout()
    return fig


def plot_vertical_impulse(rows, model: str, title: str = ""):
    """Largest vertical foot impulse (N·s) against stride frequency per speed, the 50 N·s
    bound of §3.1.8.1, and each speed's least-CoT stride frequency (dotted line, ringed)."""
    rows = [r for r in drawable(rows, model) if _finite(r.get("max_vertical_impulse"))]
    colours = speed_colours(r["speed"] for r in rows)
    fig, ax = _figure(figsize=(8, 4.6))
    for speed, rs in by_speed(rows).items():
        c = colours[speed]
        imp = [abs(float(r["max_vertical_impulse"])) for r in rs]
        _curve(ax, rs, imp, c, f"{speed:g} m/s")
        lo = least_cot(rs)
        if lo is not None:
            ax.axvline(float(lo["stride_frequency"]), color=c, ls=":", lw=1)
            ax.plot([lo["stride_frequency"]], [abs(float(lo["max_vertical_impulse"]))], "o", ms=11, mfc="none",
                    color=c)
    ax.axhline(IMPULSE_LIMIT, color="k", ls="--", lw=1.2)
    ax.set_xlabel("stride frequency (1/s)")
    ax.set_ylabel("largest vertical foot impulse (N·s)")
    ax.grid(alpha=0.3)
    if not rows:
        _empty(ax, f"no complete {model} gait stored")
    from matplotlib.lines import Line2D

    bound = Line2D([], [], color="k", ls="--", lw=1.2, label=f"{IMPULSE_LIMIT:g} N·s bound (§3.1.8.1)")
    _legends(ax, ring="least CoT of its speed\n(dotted: its stride frequency)", extra=[bound])
    _title(fig, title or f"{model}: largest vertical impulse against stride frequency", rows)
    fig.tight_layout()
    return fig


def plot_impulsive_torque(rows, model: str, title: str = ""):
    """Largest impulsive joint torque (N·m·s, any joint or ankle, any transition) against
    stride frequency per speed."""
    rows = [r for r in drawable(rows, model) if _finite(r.get("max_impulsive_torque"))]
    colours = speed_colours(r["speed"] for r in rows)
    fig, ax = _figure(figsize=(8, 4.6))
    for speed, rs in by_speed(rows).items():
        _curve(ax, rs, [abs(float(r["max_impulsive_torque"])) for r in rs], colours[speed], f"{speed:g} m/s")
    ax.set_xlabel("stride frequency (1/s)")
    ax.set_ylabel("largest impulsive torque (N·m·s)")
    ax.grid(alpha=0.3)
    if not rows:
        _empty(ax, f"no complete {model} gait stored")
    _legends(ax, ring=None)
    _title(fig, title or f"{model}: largest impulsive torque against stride frequency", rows)
    fig.tight_layout()
    return fig


def plot_joint_impulses(rows, model: str, title: str = ""):
    """Impulsive torque (N·m·s, signed, CONVENTIONS §2) of the haunch, the shoulder and (with
    a spine) the spine at every transition: marker per transition, colour per speed, against
    stride frequency (transitions side by side). Reads the gait documents."""
    rows = drawable(rows, model)
    joints = ["hip_rear", "hip_front"] + (["spine"] if any(document(r)["kind"] == "articulated" for r in rows)
                                          else [])
    colours = speed_colours(r["speed"] for r in rows)
    fig, axes = _figure(1, len(joints), figsize=(4.6 * len(joints), 4.6), squeeze=False)
    axes = axes[0]
    sfs = sorted({float(r["stride_frequency"]) for r in rows})
    step = min(np.diff(sfs)) if len(sfs) > 1 else 0.3
    offset = {lab: (i - 2) * 0.12 * step for i, lab in enumerate(TRANSITION_MARKERS)}
    for r in rows:
        doc = document(r)
        c = colours[float(r["speed"])]
        for t in doc["transitions"]:
            for ax, j in zip(axes, joints, strict=True):
                v = t["impulses"]["joints"].get(j)
                if v is None:
                    continue
                ax.plot([float(r["stride_frequency"]) + offset[t["label"]]], [v], TRANSITION_MARKERS[t["label"]],
                        ms=5, color=c, mfc=c if r["feasible"] else "none")
    from matplotlib.lines import Line2D

    for ax, j in zip(axes, joints, strict=True):
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_title(JOINT_NAMES[j], fontsize=10)
        ax.set_xlabel("stride frequency (1/s)")
        ax.set_ylabel("impulsive torque (N·m·s)")
        ax.grid(alpha=0.3)
    if not rows:
        _empty(axes[0], f"no complete {model} gait stored")
    axes[0].legend(handles=[Line2D([], [], marker=TRANSITION_MARKERS[k], color="0.3", ls="none", label=v)
                            for k, v in TRANSITION_NAMES.items()]
                   + [Line2D([], [], marker="o", color="0.3", mfc="none", ls="none", label="hollow: infeasible")],
                   fontsize=7, loc="best", framealpha=0.8)
    axes[-1].legend(handles=[Line2D([], [], marker="s", color=c, ls="none", label=f"{s:g} m/s")
                             for s, c in colours.items()], fontsize=7, loc="best", title="speed", title_fontsize=7,
                    ncol=2, framealpha=0.8)
    _title(fig, title or f"{model}: impulsive torques by joint at each transition", rows)
    fig.tight_layout()
    return fig


def plot_energy_fractions(rows, model: str, title: str = ""):
    """Fraction of the stride's work (eq. 3.11) done at each transition and stance (41a,
    1a1b, 1b2, 2, 23, 34, 4): one panel per speed, one stacked bar per stride frequency, each
    speed's least-CoT feasible gait outlined and starred; infeasible gaits faded and hatched.
    Reads ``metrics.work_shares`` of the gait documents."""
    rows = [r for r in drawable(rows, model) if (document(r).get("metrics") or {}).get("work_shares")]
    groups = by_speed(rows)
    n = max(1, len(groups))
    ncol = min(4, n)
    nrow = math.ceil(n / ncol)
    fig, axes = _figure(nrow, ncol, figsize=(3.3 * ncol + 0.6, 3.0 * nrow + 1.0), squeeze=False, sharey=True)
    colours = {p: f"C{i}" for i, p in enumerate(WORK_PARTS)}
    sfs = sorted({float(r["stride_frequency"]) for r in rows})
    step = min(np.diff(sfs)) if len(sfs) > 1 else 0.3
    width = 0.75 * step
    for ax, (speed, rs) in zip(axes.ravel(), groups.items(), strict=False):
        sf = np.array([float(r["stride_frequency"]) for r in rs])
        ax.set_xlim(sfs[0] - step, sfs[-1] + step)
        lo = least_cot(rs)
        for r, x in zip(rs, sf, strict=True):
            shares = document(r)["metrics"]["work_shares"]
            bottom = 0.0
            for p in WORK_PARTS:
                v = shares.get(p) or 0.0
                ax.bar(x, v, width, bottom=bottom, color=colours[p], alpha=1.0 if r["feasible"] else 0.35,
                       hatch=None if r["feasible"] else "//", edgecolor="white", lw=0.3)
                bottom += v
            if r is lo:
                ax.bar(x, bottom, width, fill=False, edgecolor="k", lw=2)
                ax.text(x, bottom + 0.02, "★", ha="center", va="bottom", fontsize=11)
        ax.set_title(f"{speed:g} m/s", fontsize=10)
        ax.set_xlabel("stride frequency (1/s)")
        ax.set_ylim(0, 1.15)
    for ax in axes[:, 0]:
        ax.set_ylabel("fraction of the stride's work")
    for ax in axes.ravel()[len(groups):]:
        ax.set_axis_off()
    if not groups:
        axes[0, 0].set_axis_on()
        _empty(axes[0, 0], f"no complete {model} gait stored")
    from matplotlib.patches import Patch

    handles = [Patch(color=colours[p], label=PART_NAMES[p]) for p in WORK_PARTS]
    handles += [Patch(facecolor="0.8", hatch="//", edgecolor="white", label="faded: infeasible"),
                Patch(fill=False, edgecolor="k", lw=2, label="★ least CoT of its speed")]
    fig.legend(handles=handles, loc="lower center", ncol=5, fontsize=7, frameon=False)
    _title(fig, title or f"{model}: fractional energy of each transition and stance", rows)
    fig.tight_layout(rect=(0, 0.1 if nrow == 1 else 0.06, 1, 1))
    return fig


def plot_best_cot(rows, model: str, title: str = ""):
    """Least feasible cost of transport against speed (its stride frequency written beside
    it) and the impulse-limited CoT (:func:`impulse_limited`)."""
    b = {s: r for (m, s), r in best(rows).items() if m == model}
    lim = impulse_limited(rows, model)
    fig, ax = _figure(figsize=(7.5, 4.5))
    c = model_colour(model)
    if b:
        sp = sorted(b)
        ax.plot(sp, [b[s]["cost_of_transport"] for s in sp], "o-", color=c, label="least CoT (feasible)")
        for s in sp:
            ax.annotate(f"{float(b[s]['stride_frequency']):g}/s", (s, b[s]["cost_of_transport"]),
                        textcoords="offset points", xytext=(4, 5), fontsize=7, color=c)
    if lim:
        sp = sorted(lim)
        ax.plot(sp, [lim[s][1] for s in sp], "s--", color=c, mfc="none",
                label=f"CoT where the fitted impulse reaches {IMPULSE_LIMIT:g} N·s")
    if not b:
        _empty(ax, f"no feasible {model} gait stored")
    ax.set_xlabel("speed (m/s)")
    ax.set_ylabel("cost of transport (-)")
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    _title(fig, title or f"{model}: best cost of transport against speed (labels: its stride frequency)", rows)
    fig.tight_layout()
    return fig


# ----------------------------------------------------------------------------- comparisons
def _crossing_lines(ax, xs, ls, label):
    for i, x in enumerate(xs):
        ax.axvline(x, color="0.3", ls=ls, lw=1, label=label if i == 0 else None)
        ax.annotate(f"{x:.2f} m/s", (x, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -12),
                    textcoords="offset points", fontsize=7, color="0.3")


def plot_model_comparison(rows, title: str = "", pair: tuple[str, str] = MODELS):
    """The two backs of ``pair`` (rigid back, spine; default rigid and articulated): least CoT
    and impulse-limited CoT against speed (left), the spine / rigid-back ratio of each (right),
    the crossover speeds (ratio through 1) marked."""
    cmp = comparison(rows, pair)
    rigid, spine = cmp["pair"]
    fig, (a0, a1) = _figure(1, 2, figsize=(11.5, 4.5))
    for m in cmp["pair"]:
        b = {s: r for (mm, s), r in cmp["best"].items() if mm == m}
        if b:
            sp = sorted(b)
            a0.plot(sp, [b[s]["cost_of_transport"] for s in sp], "o-", color=model_colour(m), label=f"{m}, least CoT")
        lim = cmp["limited"][m]
        if lim:
            sp = sorted(lim)
            a0.plot(sp, [lim[s][1] for s in sp], "s--", mfc="none", color=model_colour(m),
                    label=f"{m}, CoT at {IMPULSE_LIMIT:g} N·s (fit)")
    a0.set_xlabel("speed (m/s)")
    a0.set_ylabel("cost of transport (-)")
    for key, ls, name in (("ratio", "-", "least CoT"), ("ratio_limited", "--", f"at {IMPULSE_LIMIT:g} N·s (fit)")):
        rat = cmp[key]
        if rat:
            sp = sorted(rat)
            a1.plot(sp, [rat[s] for s in sp], ls, marker="o" if ls == "-" else "s", color="k",
                    mfc="k" if ls == "-" else "none", label=f"{spine} / {rigid}, {name}")
    a1.axhline(1.0, color="0.5", lw=0.8)
    _crossing_lines(a1, cmp["crossings"], ":", "crossover (least CoT)")
    _crossing_lines(a1, cmp["crossings_limited"], "-.", f"crossover (at {IMPULSE_LIMIT:g} N·s)")
    _auto_log(a1, 4.0)
    a1.set_xlabel("speed (m/s)")
    a1.set_ylabel(f"{spine} / {rigid} cost of transport (-)")
    if not cmp["best"]:
        _empty(a0, "no feasible gait stored")
    if not cmp["ratio"]:
        _empty(a1, "no speed with a feasible gait of both backs")
    for ax in (a0, a1):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    _title(fig, title or (f"{rigid} against {spine}" + (" back" if cmp["pair"] == MODELS else "")
                          + ": best cost of transport"), rows)
    fig.tight_layout()
    return fig


def plot_variant_comparison(variants: dict[str, list[dict]], title: str = "", pair: tuple[str, str] = MODELS):
    """One formulation variant per line style (``{label: rows}``): the spine / rigid-back
    ratio of the least CoT of ``pair`` (default articulated / rigid) against speed (left) and
    both backs' least CoT (right); a non-physical variant (rows with ``physical`` 0) says
    NON-PHYSICAL in the legend."""
    rigid, spine = pair = tuple(pair)
    styles = ["-", "--", ":", "-.", (0, (5, 1)), (0, (3, 1, 1, 1, 1, 1))]
    markers = ["o", "s", "^", "v", "D", "P"]
    fig, (a0, a1) = _figure(1, 2, figsize=(12, 4.8))
    for k, (name, rows) in enumerate(variants.items()):
        label = name + (" — NON-PHYSICAL" if nonphysical(rows) and "NON-PHYSICAL" not in name else "")
        cmp = comparison(rows, pair)
        ls, mk = styles[k % len(styles)], markers[k % len(markers)]
        sp = sorted(cmp["ratio"])  # every variant in the legend, said when it has nothing to draw
        a0.plot(sp, [cmp["ratio"][s] for s in sp], ls=ls, marker=mk, color=f"C{k}",
                label=label if sp else f"{label}: no speed with both backs feasible")
        if not cmp["best"]:
            a1.plot([], [], ls=ls, marker=mk, color="0.5", label=f"{label}: no feasible gait")
        for m in pair:
            b = {s: r for (mm, s), r in cmp["best"].items() if mm == m}
            if b:
                sp = sorted(b)
                a1.plot(sp, [b[s]["cost_of_transport"] for s in sp], ls=ls, marker=mk, ms=4, color=model_colour(m),
                        label=f"{m}: {label}")
    a0.axhline(1.0, color="0.5", lw=0.8)
    _auto_log(a0, 4.0)
    a0.set_ylabel(f"{spine} / {rigid} least cost of transport (-)")
    a1.set_ylabel("least cost of transport (-)")
    for ax in (a0, a1):
        ax.set_xlabel("speed (m/s)")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), frameon=False)
    for ax, what in ((a0, "no speed with a feasible gait of both backs"), (a1, "no feasible gait stored")):
        if not any(len(line.get_xdata()) for line in ax.lines if not line.get_label().startswith("_")):
            _empty(ax, what)
    fig.suptitle(title or ("the effect of each modelling choice (one line style per formulation variant)"
                           + ("" if pair == MODELS else f": {rigid} against {spine}")), fontsize=11)
    fig.tight_layout()
    return fig


__all__ = ["MODELS", "WORK_PARTS", "back_pair", "back_pairs", "best", "by_speed", "comparison", "document",
           "drawable", "final_rows", "has_spine", "impulse_limited", "least_cot", "model_colour", "models_of",
           "nonphysical", "pair_suffix", "plot_best_cot", "plot_cot_and_work", "plot_energy_fractions",
           "plot_impulsive_torque", "plot_joint_impulses", "plot_model_comparison", "plot_variant_comparison",
           "plot_vertical_impulse", "speed_colours"]
