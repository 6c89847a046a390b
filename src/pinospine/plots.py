"""Figures of a gait and of a sweep (matplotlib, headless-safe).

Every figure is drawn from a :class:`~pinospine.gait.GaitResult` or from its JSON document
(:func:`~pinospine.gait.load_gait`) and from results-store rows, so anything plotted can be
re-checked from the stored data. Functions return a ``matplotlib.figure.Figure``;
:func:`save_gait_figures` writes the standard set as PNG.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .cycle import PHASE_LABELS, TRANSITION_LABELS
from .documents import gait_document
from .models import load_model


def _headless() -> None:
    """Draw with Agg unless a file backend is active."""
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo"):
        try:
            matplotlib.use("Agg")
        except Exception:  # noqa: BLE001 - keep whatever backend is active
            pass


def _figure(*args, **kwargs):
    _headless()
    import matplotlib.pyplot as plt

    return plt.subplots(*args, **kwargs)


def _phase_series(doc):
    """(label, kind, t0, trajectory dict) for every phase that has a trajectory."""
    t0 = 0.0
    for p in doc["phases"]:
        if "trajectory" in p:
            yield p["label"], p["kind"], t0, p["trajectory"]
        t0 += p["duration"]


PHASE_CODES = ("phases: 1b descending extended flight, 2 front stance, 3 gathered flight, 4 rear stance, "
               "1a ascending extended flight.  transitions: 1b2 front touchdown, 23 front lift-off, "
               "34 rear touchdown, 41a rear lift-off, 1a1b mid-flight (apex)")
PHASE_NAMES = {"1b": "1b descending extended flight", "2": "2 front stance", "3": "3 gathered flight",
               "4": "4 rear stance", "1a": "1a ascending extended flight"}
STANCE_FOOT = {"2": "front", "4": "rear"}
FOOT_COLOURS = {"front": "C0", "rear": "C1"}
BACK_COLOURS = {"rigid": "tab:blue", "articulated": "tab:red"}  # by the kind of back (CONVENTIONS §1)
TRANSITION_NAMES = {"1b2": "1b2 front touchdown", "23": "23 front lift-off", "34": "34 rear touchdown",
                    "41a": "41a rear lift-off", "1a1b": "1a1b mid-flight"}
TRANSITION_COLOURS = {"1b2": "tab:blue", "23": "tab:orange", "34": "tab:green", "41a": "tab:red",
                      "1a1b": "tab:purple"}
# the bodies of both kinds of model, in the order their kinetic-energy parts are drawn
BODY_ORDER = ("torso", "rear_torso", "front_torso", "rear_upper_leg", "rear_lower_leg", "front_upper_leg",
              "front_lower_leg")


def gait_title(doc: dict) -> str:
    """``model, v m/s, SF strides/s, CoT c`` (and "infeasible", "NON-PHYSICAL" where so)."""
    cot = doc.get("cost_of_transport")
    text = (f"{doc['model']}, {doc['speed']:g} m/s, {doc['stride_frequency']:g} strides/s, "
            f"CoT {cot:.3f}" if cot is not None else f"{doc['model']}, {doc['speed']:g} m/s, "
            f"{doc['stride_frequency']:g} strides/s, CoT -")
    if not doc.get("feasible"):
        text += " (infeasible)"
    if not _physical(doc):
        text += " - NON-PHYSICAL"
    return text


def _physical(doc: dict) -> bool:
    if "physical" in doc:
        return bool(doc["physical"])
    return (doc.get("formulation") or {}).get("torque_mapping", "physical") == "physical"


def work_text(doc: dict, short: bool = False) -> str:
    """Both measures of the stride's work (docs/formulation.md, "The cost of transport's
    measure"), those the document's ``metrics`` hold: ``kinetic_energy_work`` (eq. 3.11, the
    absolute kinetic-energy changes) and ``actuator_work`` (every actuator's absolute work),
    with their ratio; ``""`` when it holds neither. ``short``: the form of a legend entry."""
    met = doc.get("metrics") or {}
    ke, act = met.get("kinetic_energy_work"), met.get("actuator_work")
    ke = float(ke) if ke is not None and math.isfinite(float(ke)) else None
    act = float(act) if act is not None and math.isfinite(float(act)) else None
    ratio = act / ke if ke and act is not None else None
    if short:
        parts = ([f"{ke:.0f} J eq. 3.11"] if ke is not None else []) + \
                ([f"{act:.0f} J actuators" + (f" (×{ratio:.1f})" if ratio is not None else "")]
                 if act is not None else [])
        return "work " + " / ".join(parts) if parts else ""
    parts = ([f"{ke:.1f} J by eq. 3.11 (kinetic-energy changes)"] if ke is not None else []) + \
            ([f"{act:.1f} J by the actuators (absolute work"
              + (f", ×{ratio:.1f} eq. 3.11's)" if ratio is not None else ")")] if act is not None else [])
    if not parts:
        return ""
    cost = (doc.get("formulation") or {}).get("cost", "kinetic_energy")
    return "work per stride: " + ", ".join(parts) + ("; the CoT uses the actuators' work"
                                                      if cost == "actuator_work" else "")


def _footer(fig, text: str = PHASE_CODES) -> None:
    fig.text(0.5, 0.01, text, ha="center", va="bottom", fontsize=7, color="0.25", wrap=True)


def transition_times(doc: dict) -> dict[str, float]:
    """Time (s from the apex) of every transition of the document: each at the end of the phase
    before it."""
    t, out = 0.0, {}
    for p, lab in zip(doc["phases"], TRANSITION_LABELS, strict=False):
        t += p["duration"]
        out[lab] = t
    return out


def vertical_momentum(doc: dict) -> dict[str, float]:
    """The stride's vertical momentum budget (N·s): ``impulses`` (sum of the transitions'
    vertical foot impulses), ``stance`` (the stance ground force Fz integrated over time, when
    the document has trajectories, else ``nan``), ``weight`` (M g T for a built-in model, else
    ``nan``) and ``share``, the impulses' fraction of impulses + stance (of M g T without
    trajectories)."""
    imp = sum(t["impulses"]["force"][1] for t in doc["transitions"] if t["impulses"].get("force") is not None)
    stance = math.nan
    for _label, _kind, _t0, tr in _phase_series(doc):
        if tr.get("ground_force") is not None:
            fz, t = np.asarray(tr["ground_force"])[:, 1], np.asarray(tr["t"])
            stance = (0.0 if math.isnan(stance) else stance) + float(np.sum(0.5 * (fz[1:] + fz[:-1]) * np.diff(t)))
    weight = math.nan
    if doc["model"] in ("rigid", "articulated"):
        weight = load_model(doc["model"]).total_mass * 9.81 * sum(p["duration"] for p in doc["phases"])
    total = imp + stance if not math.isnan(stance) else weight
    return {"impulses": imp, "stance": stance, "weight": weight, "share": imp / total if total else math.nan}


def _align_zero(a, b) -> None:
    """Scale two y axes so that their zeros sit at the same height."""
    (a0, a1), (b0, b1) = a.get_ylim(), b.get_ylim()
    fa = -a0 / (a1 - a0) if a1 > a0 else 0.0
    fb = -b0 / (b1 - b0) if b1 > b0 else 0.0
    f = min(max(fa, fb, 0.0), 0.9)
    if f > 0:
        a.set_ylim(-f * max(a1, 1e-9) / (1 - f), max(a1, 1e-9))
        b.set_ylim(-f * max(b1, 1e-9) / (1 - f), max(b1, 1e-9))


def plot_ground_forces(gait):
    """Stance ground force on the foot (N, left axis) and the transitions' foot impulses (N·s,
    right axis, stems at their instants) through the stride (cf. Figs. 3.7-3.12); the title
    states the share of the stride's vertical momentum the impulses carry."""
    doc = gait_document(gait)
    fig, ax = _figure(figsize=(9, 5.4))
    t0 = 0.0
    for p in doc["phases"]:
        if p["label"] in STANCE_FOOT:
            ax.axvspan(t0, t0 + p["duration"], color=FOOT_COLOURS[STANCE_FOOT[p["label"]]], alpha=0.08, lw=0)
        t0 += p["duration"]
    for label, _kind, t0, tr in _phase_series(doc):
        if tr.get("ground_force") is None:
            continue
        t = t0 + np.asarray(tr["t"])
        f = np.asarray(tr["ground_force"])
        c = FOOT_COLOURS[STANCE_FOOT[label]]
        name = PHASE_NAMES[label]
        ax.plot(t, f[:, 1], color=c, label=f"{name}: Fz (N)")
        ax.plot(t, f[:, 0], "--", color=c, label=f"{name}: Fx (N)")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlim(0.0, sum(p["duration"] for p in doc["phases"]))
    ax.set_xlabel("time from the apex (s)")
    ax.set_ylabel("stance ground force on the foot (N)")
    ax2 = ax.twinx()
    times = transition_times(doc)
    for t in doc["transitions"]:
        force = t["impulses"].get("force")
        if force is None:
            continue
        x, c = times[t["label"]], FOOT_COLOURS[t["foot"]]
        ax2.vlines(x, 0.0, force[1], color=c, lw=2.5, alpha=0.6)
        ax2.plot([x], [force[1]], "D", color=c, ms=6)
        ax2.plot([x], [force[0]], "x", color=c, ms=7)
        ax2.annotate(f"{t['label']}: {force[1]:.1f} N·s", (x, force[1]), textcoords="offset points", xytext=(5, 3),
                     fontsize=7, color=c)
    ax2.set_ylabel("transition foot impulse (N·s)")
    _align_zero(ax, ax2)
    from matplotlib.lines import Line2D

    handles, _ = ax.get_legend_handles_labels()
    handles += [Line2D([], [], marker="D", color=FOOT_COLOURS[f], lw=2.5, alpha=0.8, label=f"{f} foot impulse Iz (N·s)")
                for f in ("front", "rear")]
    handles.append(Line2D([], [], marker="x", color="0.3", ls="none", label="impulse Ix (N·s)"))
    ax.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=4, frameon=False)
    vm = vertical_momentum(doc)
    if math.isnan(vm["stance"]):
        share = (f"transition impulses: sum Iz {vm['impulses']:.1f} N·s = {100 * vm['share']:.0f} % of M g T "
                 "(no trajectories stored: stance forces not drawn)")
    else:
        share = (f"transition impulses carry {100 * vm['share']:.0f} % of the stride's vertical momentum "
                 f"(sum Iz {vm['impulses']:.1f} N·s, stance integral of Fz {vm['stance']:.1f} N·s)")
    ax.set_title(f"{gait_title(doc)}\n{share}", fontsize=9)
    _footer(fig)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


def _model_figure(gait, figsize):
    """(document, model (None for a model neither built-in nor derived), figure, axes)."""
    doc = gait_document(gait)
    m = _named_model(doc)
    fig, ax = _figure(figsize=figsize)
    return doc, m, fig, ax


def _named_model(doc: dict):
    """The model of a document when its name is a built-in or derived model's (else None)."""
    from .robots import parse_name

    return load_model(doc["model"]) if doc["model"] in ("rigid", "articulated") or parse_name(doc["model"]) else None


def plot_energy(gait):
    """Kinetic, potential and total energy (J) through the stride; phases labelled, transitions
    marked; both measures of the stride's work (:func:`work_text`) in the title."""
    doc, m, fig, ax = _model_figure(gait, (9, 4.6))
    work = work_text(doc)
    ax.set_title(gait_title(doc) + (f"\n{work}" if work else ""), fontsize=9)
    if m is None:
        return fig
    for label, _kind, t0, tr in _phase_series(doc):
        q, qd = np.asarray(tr["q"]), np.asarray(tr["qd"])
        ke = np.array([m.kinetic_energy(a, b) for a, b in zip(q, qd, strict=True)])
        pe = np.array([m.potential_energy(a) for a in q])
        t = t0 + np.asarray(tr["t"])
        first = label == PHASE_LABELS[0]
        ax.plot(t, ke, "C0", label="kinetic" if first else None)
        ax.plot(t, pe, "C1", label="potential" if first else None)
        ax.plot(t, ke + pe, "C2", label="total" if first else None)
        ax.axvline(t[-1], color="0.8", lw=0.5, label="transition" if first else None)
        ax.text(0.5 * (t[0] + t[-1]), (ke + pe).max(), label, fontsize=8, va="bottom", ha="center")
    ax.set_xlabel("time from the apex (s)")
    ax.set_ylabel("energy (J)")
    ax.legend(fontsize=8, loc="center right")
    _footer(fig)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


def plot_work_shares(gait):
    """Share of each transition and stance in the total work (eq. 3.11; the fractional-energy charts)."""
    doc = gait_document(gait)
    parts = (doc.get("metrics") or {}).get("work_parts") or {}
    labels = [lab for lab in ("41a", "1a1b", "1b2", "2", "23", "34", "4") if lab in parts]
    values = np.array([parts[lab] for lab in labels])
    fig, ax = _figure(figsize=(7, 4.6))
    if values.sum() > 0:
        ax.bar(labels, values / values.sum(), color=["C3" if lab in ("2", "4") else "C0" for lab in labels])
    from matplotlib.patches import Patch

    ax.legend(handles=[Patch(color="C0", label="transition (|kinetic energy change|)"),
                       Patch(color="C3", label="stance (|kinetic energy change|)")], fontsize=8)
    ax.set_xlabel("transition or stance")
    ax.set_ylabel("share of total work (-)")
    work = doc["total_work"]
    ax.set_title(f"{gait_title(doc)}\ntotal work {work if work is not None else float('nan'):.1f} J", fontsize=9)
    _footer(fig)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    return fig


def _draw_body(ax, m, q, colour, stance: str | None = None, lw: float = 1.5, alpha: float = 1.0) -> None:
    """The stick figure of configuration ``q``; the stance foot marked with a black triangle."""
    pts = m.points(np.asarray(q))
    chains = ([pts["hip_rear"], pts["base"], pts["hip_front"]], [pts["hip_rear"], pts["knee_rear"], pts["foot_rear"]],
              [pts["hip_front"], pts["knee_front"], pts["foot_front"]])
    for chain in chains:
        xy = np.array(chain)
        ax.plot(xy[:, 0], xy[:, 1], "-o", color=colour, ms=2, lw=lw, alpha=alpha)
    if stance is not None:
        foot = pts[f"foot_{stance}"]
        ax.plot([foot[0]], [foot[1]], "^", color="k", ms=7)


def plot_stick_figures(gait):
    """The body at the start of every phase (cf. Figs. 4.1 and 4.13)."""
    doc, m, fig, ax = _model_figure(gait, (10, 3.4))
    ax.set_title(gait_title(doc), fontsize=9, pad=16)
    if m is None:
        return fig
    for i, p in enumerate(doc["phases"]):
        c = f"C{i}"
        _draw_body(ax, m, p["q0"], c, STANCE_FOOT.get(p["label"]))
        pts = m.points(np.asarray(p["q0"]))
        ax.text(pts["base"][0], pts["base"][1] + 0.08, p["label"], color=c, ha="center", fontsize=8)
        ax.plot([], [], "-", color=c, label=f"start of {PHASE_NAMES[p['label']]}")
    ax.plot([], [], "^", color="k", ls="none", label="stance foot")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    _footer(fig)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    return fig


# ----------------------------------------------------------------------------- several gaits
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


def plot_cot_map(rows: list[dict], stage: str = "optimisation"):
    """Cost of transport against stride frequency, one line per model and speed (store rows)."""
    fig, ax = _figure(figsize=(7, 4))
    rows = [r for r in rows if r["stage"] == stage and r.get("cost_of_transport") is not None]
    for (model, marker) in (("rigid", "o"), ("articulated", "s")):
        for speed in sorted({r["speed"] for r in rows if r["model"] == model}):
            pts = sorted((r["stride_frequency"], r["cost_of_transport"], r["feasible"]) for r in rows
                         if r["model"] == model and r["speed"] == speed)
            sf, cot, feas = (np.array(v) for v in zip(*pts, strict=True))
            line, = ax.plot(sf, cot, "-", marker=marker, label=f"{model} {speed:g} m/s", mfc="none")
            if np.any(feas):
                ax.plot(sf[feas.astype(bool)], cot[feas.astype(bool)], marker, color=line.get_color())
    ax.set_xlabel("stride frequency (1/s)")
    ax.set_ylabel("cost of transport")
    ax.set_title("filled markers: feasible gaits")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def save_gait_figures(gait, folder: str | Path, prefix: str = "") -> list[Path]:
    """Write the gait figures as PNG into ``folder``; returns the paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for name, fn in (("ground_forces", plot_ground_forces), ("energy", plot_energy),
                     ("work_shares", plot_work_shares), ("stick_figures", plot_stick_figures)):
        fig = fn(gait)
        path = folder / f"{prefix}{name}.png"
        fig.savefig(path, dpi=110)
        out.append(path)
        import matplotlib.pyplot as plt

        plt.close(fig)
    return out


__all__ = ["BACK_COLOURS", "BODY_ORDER", "PHASE_CODES", "TRANSITION_COLOURS", "TRANSITION_LABELS", "TRANSITION_NAMES",
           "energy_curves", "gait_title", "largest_transitions", "plot_best_gait_energy", "plot_cot_map", "plot_energy",
           "plot_energy_through_stride", "plot_ground_forces", "plot_stick_figures", "plot_stick_time_lapse",
           "plot_transition_energy", "plot_work_shares", "save_gait_figures", "transition_energy", "transition_times",
           "vertical_momentum", "work_text"]
