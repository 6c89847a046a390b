"""Figures of a few gaits through their stride, side by side (matplotlib, headless-safe): the
energies and the kinetic-energy change by transition through the stride, the stick-figure time
lapse, the best gaits' energy curves — what the analysis report (:mod:`pinospine.report`) draws
for a few stride frequencies or each back's best gaits. The one-gait figures and their shared
drawing helpers are :mod:`pinospine.plots`; every function here returns a
``matplotlib.figure.Figure``.
"""

from __future__ import annotations

import numpy as np

from .cycle import PHASE_LABELS, TRANSITION_LABELS
from .documents import gait_document
from .models import load_model
from .plots import (
    BACK_COLOURS,
    BODY_ORDER,
    PHASE_NAMES,
    STANCE_FOOT,
    TRANSITION_COLOURS,
    TRANSITION_NAMES,
    _draw_body,
    _figure,
    _footer,
    _headless,
    _phase_series,
    _physical,
    gait_title,
    transition_times,
    work_text,
)


def energy_curves(gait) -> dict[str, np.ndarray]:
    """Kinetic and potential energy (J) on the trajectory samples of a gait (GaitResult or
    document with trajectories): ``{"fraction": t * SF (0..1 through the stride), "kinetic",
    "potential", "transitions": {label: fraction}}``."""
    doc = gait_document(gait)
    m = load_model(doc["model"])
    t, ke, pe = [], [], []
    for _label, _kind, t0, tr in _phase_series(doc):
        for time, q, qd in zip(tr["t"], tr["q"], tr["qd"], strict=True):
            t.append(t0 + time)
            ke.append(m.kinetic_energy(q, qd))
            pe.append(m.potential_energy(q))
    if not t:
        raise ValueError("the gait has no trajectories (save it with trajectories=True, or re-evaluate it)")
    sf = doc["stride_frequency"]
    return {"fraction": np.asarray(t) * sf, "kinetic": np.asarray(ke), "potential": np.asarray(pe),
            "transitions": {k: v * sf for k, v in transition_times(doc).items()}}


def _gait_label(doc: dict, work: bool = False) -> str:
    """``SF strides/s, CoT c`` (and "(infeasible)"); ``work``: both measures of the work on a
    second line (:func:`work_text`), when the document has them."""
    cot = doc.get("cost_of_transport")
    text = (f"{doc['stride_frequency']:g} strides/s, CoT {cot:.3f}" if cot is not None else
            f"{doc['stride_frequency']:g} strides/s") + ("" if doc.get("feasible") else " (infeasible)")
    w = work_text(doc, short=True) if work else ""
    return f"{text}\n{w}" if w else text


_TRANSITION_MARKERS = {"1b2": "o", "23": "s", "34": "^", "41a": "v", "1a1b": "D"}


def plot_energy_through_stride(gaits, title: str = ""):
    """Kinetic (left) and potential (right) energy (J) against the fraction of the stride for
    several gaits (GaitResults or documents with trajectories), one colour per gait, the
    transitions marked on every curve; each gait's legend entry gives both measures of its
    work (:func:`work_text`)."""
    import matplotlib
    from matplotlib.lines import Line2D

    docs = [gait_document(g) for g in gaits]
    fig, (a0, a1) = _figure(1, 2, figsize=(11.5, 4.4))
    cmap = matplotlib.colormaps["plasma"]
    for i, doc in enumerate(docs):
        c = cmap(0.85 * i / max(1, len(docs) - 1))
        e = energy_curves(doc)
        for ax, key in ((a0, "kinetic"), (a1, "potential")):
            ax.plot(e["fraction"], e[key], color=c, label=_gait_label(doc, work=True))
            for lab, x in e["transitions"].items():
                ax.plot([x], [np.interp(x, e["fraction"], e[key])],
                        _TRANSITION_MARKERS[lab], color=c, ms=5, mfc="white")
    for ax, what in ((a0, "kinetic energy (J)"), (a1, "potential energy (J)")):
        ax.set_xlabel("fraction of the stride from the apex (-)")
        ax.set_ylabel(what)
        ax.grid(alpha=0.3)
    if docs:
        a0.legend(fontsize=7, loc="best")
    a1.legend(handles=[Line2D([], [], marker=mk, color="0.3", mfc="white", ls="none", label=lab)
                       for lab, mk in _TRANSITION_MARKERS.items()], fontsize=7, loc="best", title="transition",
              title_fontsize=7)
    if not title and docs:
        d = docs[0]
        title = f"{d['model']}, {d['speed']:g} m/s: energy through the stride"
        if not _physical(d):
            title += " - NON-PHYSICAL"
    fig.suptitle(title, fontsize=11)
    _footer(fig)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


def transition_energy(gait) -> dict[str, dict]:
    """The kinetic-energy jump of every transition of a gait (GaitResult or document), in cycle
    order: ``{label: {"time": s from the apex, "before": J, "after": J, "change": J (the
    transition's kinetic_energy_change), "bodies": {body: (translational, rotational)} J}}``.
    ``bodies`` is the document's ``energy_by_body`` (empty when it has none); its parts sum to
    ``change``."""
    doc = gait_document(gait)
    m = load_model(doc["model"])
    times = transition_times(doc)
    out = {}
    for t in doc["transitions"]:
        parts = t.get("energy_by_body") or {}
        out[t["label"]] = {"time": times[t["label"]], "before": m.kinetic_energy(t["q"], t["qd_before"]),
                           "after": m.kinetic_energy(t["q"], t["qd_after"]), "change": t["kinetic_energy_change"],
                           "bodies": {b: (float(e["translational"]), float(e["rotational"]))
                                      for b, e in parts.items()}}
    return out


def largest_transitions(gait, n: int = 2) -> list[str]:
    """The labels of the ``n`` transitions of largest absolute kinetic-energy change, largest
    first."""
    doc = gait_document(gait)
    ts = [t for t in doc["transitions"] if t.get("kinetic_energy_change") is not None]
    return [t["label"] for t in sorted(ts, key=lambda t: -abs(t["kinetic_energy_change"]))[:n]]


def _body_name(body: str) -> str:
    return body.replace("_", " ")


def plot_transition_energy(gaits, title: str = ""):
    """The kinetic-energy change through the stride, coloured by transition, for several gaits
    (GaitResults or documents with trajectories; the report draws a few stride frequencies at
    one speed).

    Left: the kinetic energy (J) against time from the apex, one line style per gait (its
    legend entry gives both measures of its work, :func:`work_text`), each transition's jump
    drawn as a vertical segment from the energy before it to the energy after it, one colour
    per transition (1b2, 23, 34, 41a, 1a1b); each gait's two largest jumps are written beside
    them. Right: for every gait (one row each), its two transitions of largest
    |ΔKE| split per body into the translational (solid) and rotational (hatched) parts of the
    change (``energy_by_body``; the bars of a panel sum to the transition's
    ``kinetic_energy_change``, written in its title). A bar panel's ``gid`` is
    ``transition_bars:<index of the gait>:<label>``."""
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    _headless()
    docs = [gait_document(g) for g in gaits]
    n = max(1, len(docs))
    fig = plt.figure(figsize=(14, 2.3 * n + 2.4))
    grid = fig.add_gridspec(n, 3, width_ratios=(2.3, 1, 1))
    ax = fig.add_subplot(grid[:, 0])
    styles = ["-", "--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1, 1, 1))]
    greys = ["0.05", "0.3", "0.5", "0.65", "0.2", "0.4"]
    bodies = [b for b in BODY_ORDER if any(b in t.get("energy_by_body", {}) for d in docs for t in d["transitions"])]
    bodies += sorted({b for d in docs for t in d["transitions"] for b in t.get("energy_by_body", {})} - set(bodies))
    handles = []
    first_bar = None
    for i, doc in enumerate(docs):
        ls, c = styles[i % len(styles)], greys[i % len(greys)]
        m = load_model(doc["model"])
        for _label, _kind, t0, tr in _phase_series(doc):  # phase by phase: the jumps are the segments
            ke = [m.kinetic_energy(q, qd) for q, qd in zip(tr["q"], tr["qd"], strict=True)]
            ax.plot(t0 + np.asarray(tr["t"]), ke, ls=ls, color=c, lw=1.3)
        handles.append(Line2D([], [], ls=ls, color=c, lw=1.3, label=_gait_label(doc, work=True)))
        jumps = transition_energy(doc)
        top = largest_transitions(doc)
        for lab, j in jumps.items():
            ax.vlines(j["time"], j["before"], j["after"], color=TRANSITION_COLOURS[lab], lw=4, alpha=0.85, zorder=3)
            if lab in top:
                ax.annotate(f"{j['change']:+.1f} J", (j["time"], 0.5 * (j["before"] + j["after"])),
                            textcoords="offset points", xytext=(5, 8 - 9 * (i % 4)), fontsize=7, va="center",
                            color=TRANSITION_COLOURS[lab])
        for k, lab in enumerate(top):
            bx = fig.add_subplot(grid[i, 1 + k], sharex=first_bar,
                                 sharey=fig.axes[-1] if k == 1 else None)
            first_bar = first_bar or bx
            bx.set_gid(f"transition_bars:{i}:{lab}")
            j = jumps[lab]
            x = np.arange(len(bodies))
            tr_part = [j["bodies"].get(b, (0.0, 0.0))[0] for b in bodies]
            rot_part = [j["bodies"].get(b, (0.0, 0.0))[1] for b in bodies]
            colour = TRANSITION_COLOURS[lab]
            bx.bar(x - 0.2, tr_part, 0.4, color=colour)
            bx.bar(x + 0.2, rot_part, 0.4, color=colour, alpha=0.45, hatch="///", edgecolor="white")
            bx.axhline(0.0, color="k", lw=0.5)
            bx.grid(alpha=0.3, axis="y")
            bx.set_title(f"{doc['stride_frequency']:g}/s, {TRANSITION_NAMES[lab]}: ΔKE {j['change']:+.1f} J",
                         fontsize=8)
            if not j["bodies"]:
                bx.text(0.5, 0.5, "no per-body split stored", ha="center", va="center", transform=bx.transAxes,
                        fontsize=8, color="0.3")
            if k == 0:
                bx.set_ylabel("ΔKE (J)")
            bx.set_xticks(x, [_body_name(b) for b in bodies], rotation=30, ha="right", fontsize=7)
            if i == len(docs) - 1:
                bx.set_xlabel("body")
            else:
                bx.tick_params(labelbottom=False)
    ax.set_xlabel("time from the apex (s)")
    ax.set_ylabel("kinetic energy (J)")
    ax.grid(alpha=0.3)
    if not docs:
        ax.text(0.5, 0.5, "no gait", ha="center", va="center", transform=ax.transAxes)
    handles += [Line2D([], [], color=TRANSITION_COLOURS[lab], lw=4, label=f"jump at {TRANSITION_NAMES[lab]}")
                for lab in TRANSITION_LABELS]
    handles += [Patch(color="0.4", label="translational part"),
                Patch(facecolor="0.4", alpha=0.45, hatch="///", edgecolor="white", label="rotational part")]
    ax.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2, frameon=False)
    if not title and docs:
        d = docs[0]
        title = f"{d['model']}, {d['speed']:g} m/s: kinetic-energy change at each transition"
    if docs and not _physical(docs[0]) and "NON-PHYSICAL" not in title:
        title += " - NON-PHYSICAL"
    fig.suptitle(title or "kinetic-energy change at each transition", fontsize=11)
    _footer(fig)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    return fig


def _stance_at(doc: dict, t: float) -> str | None:
    t0 = 0.0
    for p in doc["phases"]:
        if t0 - 1e-12 <= t < t0 + p["duration"]:
            return STANCE_FOOT.get(p["label"])
        t0 += p["duration"]
    return None


def _phase_at(doc: dict, t: float) -> str:
    t0 = 0.0
    for p in doc["phases"]:
        if t < t0 + p["duration"]:
            return p["label"]
        t0 += p["duration"]
    return doc["phases"][-1]["label"]


def plot_stick_time_lapse(gaits, frames: int | None = None, title: str = "", labels=None):
    """Stick-figure time lapse of the stride for several gaits (GaitResults or documents with
    trajectories): one row per gait, the body at ``frames`` evenly spaced instants from the apex
    (default: about one per 0.55 m of stride, 4 to 10, thin lines) and at the start of every
    phase (thick lines: the short stances are always shown), coloured by phase, the stance foot
    marked; every row on the same scale. ``labels``: one row title per gait (default: its
    title)."""
    from .playback import stride_frames

    docs = [gait_document(g) for g in gaits]
    n = max(1, len(docs))
    span = max([d["stride_length"] for d in docs] or [1.0])
    drawn = []
    top = 0.9
    for doc in docs:
        k = frames or int(np.clip(round(doc["stride_length"] / 0.55), 4, 10))
        times, qs = stride_frames(doc, fps=k * doc["stride_frequency"], strides=1)
        keep = times < (1.0 - 1e-9) / doc["stride_frequency"]  # not the next stride's apex (rounding)
        times, qs = times[keep], qs[keep]
        items = [(_phase_at(doc, t), _stance_at(doc, t), q, 1.0) for t, q in zip(times, qs, strict=True)]
        items += [(p["label"], STANCE_FOOT.get(p["label"]), np.asarray(p["q0"]), 2.2) for p in doc["phases"]]
        drawn.append(items)
        top = max(top, max(float(q[1]) for _, _, q, _ in items) + 0.45)
    row = 10.0 * (top + 0.05) / (span + 1.6) + 0.6
    fig, axes = _figure(n, 1, figsize=(11, 0.9 + n * row), squeeze=False, sharex=True)
    axes = axes[:, 0]
    for i, (ax, doc, items) in enumerate(zip(axes, docs, drawn, strict=False)):
        m = load_model(doc["model"])
        for lab, stance, q, lw in items:
            _draw_body(ax, m, q, f"C{PHASE_LABELS.index(lab)}", stance, lw=lw, alpha=1.0 if lw > 1 else 0.75)
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xlim(-0.8, span + 0.8)
        ax.set_ylim(-0.05, top)
        ax.set_aspect("equal")
        ax.set_ylabel("z (m)")
        ax.set_title(labels[i] if labels else gait_title(doc), fontsize=8, loc="left")
    axes[-1].set_xlabel("x (m), from the centre of mass at the apex")
    if not docs:
        axes[0].text(0.5, 0.5, "no gait", ha="center", va="center", transform=axes[0].transAxes)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=f"C{i}", label=PHASE_NAMES[lab]) for i, lab in enumerate(PHASE_LABELS)]
    handles += [Line2D([], [], marker="^", color="k", ls="none", label="stance foot"),
                Line2D([], [], color="0.3", lw=2.2, label="start of a phase"),
                Line2D([], [], color="0.3", lw=1.0, label="evenly spaced instant")]
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=7, frameon=False)
    fig.suptitle(title or "stride time lapse (evenly spaced instants from the apex, and each phase's start)",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0.5 / (0.9 + n * row) + 0.04, 1, 1))
    return fig


def plot_best_gait_energy(gaits: dict, title: str = ""):
    """Kinetic (top row) and potential (bottom row) energy (J) through the stride of the best
    gait of each model, one column per speed (``{(model, speed): gait}``, gaits with
    trajectories); colour per back (blue rigid, red with a spine joint); each legend entry
    gives both measures of the gait's work (:func:`work_text`)."""
    speeds = sorted({s for _, s in gaits})
    n = max(1, len(speeds))
    fig, axes = _figure(2, n, figsize=(max(8.0, 3.8 * n + 0.8), 6.6), squeeze=False, sharex=True)
    for j, s in enumerate(speeds):
        for (model, speed), g in sorted(gaits.items()):
            if speed != s:
                continue
            doc = gait_document(g)
            e = energy_curves(doc)
            c = BACK_COLOURS["articulated" if doc.get("kind") == "articulated" else "rigid"]
            label = f"{model}, {_gait_label(doc, work=True)}"
            axes[0, j].plot(e["fraction"], e["kinetic"], color=c, label=label)
            axes[1, j].plot(e["fraction"], e["potential"], color=c, label=label)
        axes[0, j].set_title(f"{s:g} m/s", fontsize=10)
        axes[0, j].legend(fontsize=6.5, loc="best")
        axes[1, j].set_xlabel("fraction of the stride (-)")
    for i, what in enumerate(("kinetic energy (J)", "potential energy (J)")):
        axes[i, 0].set_ylabel(what)
        for ax in axes[i]:
            ax.grid(alpha=0.3)
    if not gaits:
        axes[0, 0].text(0.5, 0.5, "no best gait", ha="center", va="center", transform=axes[0, 0].transAxes)
    fig.suptitle(title or "energy through the stride of each back's best gait", fontsize=11)
    fig.tight_layout()
    return fig


__all__ = [
    "energy_curves",
    "largest_transitions",
    "plot_best_gait_energy",
    "plot_energy_through_stride",
    "plot_stick_time_lapse",
    "plot_transition_energy",
    "transition_energy",
]
