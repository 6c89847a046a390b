"""Figures of a gait and of a sweep (matplotlib, headless-safe); figures of several gaits through
their stride side by side are :mod:`pinospine.stride_figures`.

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
    """The measures of the stride's work (docs/formulation.md, "The cost of transport's
    measure"), those the document's ``metrics`` hold: ``kinetic_energy_work`` (eq. 3.11, the
    absolute kinetic-energy changes), ``actuator_work`` (every actuator's absolute work, each
    joint impulse at its net work) with its ratio to eq. 3.11's, and ``absolute_power_work``
    (every actuator's |power| integrated through every impulse), ``absolute_power_ankle_work`` (the
    same with the ankle an actuator of its own); ``""`` when it holds none.
    ``short``: the form of a legend entry."""
    met = doc.get("metrics") or {}

    def num(key):
        v = met.get(key)
        return float(v) if v is not None and math.isfinite(float(v)) else None

    ke, act, ab = num("kinetic_energy_work"), num("actuator_work"), num("absolute_power_work")
    ank = num("absolute_power_ankle_work")
    ratio = act / ke if ke and act is not None else None
    if short:
        parts = ([f"{ke:.0f} J eq. 3.11"] if ke is not None else []) + \
                ([f"{act:.0f} J actuators" + (f" (×{ratio:.1f})" if ratio is not None else "")]
                 if act is not None else []) + \
                ([f"{ab:.0f} J absolute power"] if ab is not None else []) + \
                ([f"{ank:.0f} J with the ankle actuated"] if ank is not None else [])
        return "work " + " / ".join(parts) if parts else ""
    parts = ([f"{ke:.1f} J by eq. 3.11 (kinetic-energy changes)"] if ke is not None else []) + \
            ([f"{act:.1f} J by the actuators (absolute work"
              + (f", ×{ratio:.1f} eq. 3.11's)" if ratio is not None else ")")] if act is not None else []) + \
            ([f"{ab:.1f} J of absolute power (through every impulse)"] if ab is not None else []) + \
            ([f"{ank:.1f} J of absolute power with the ankle actuated"] if ank is not None else [])
    if not parts:
        return ""
    cost = (doc.get("formulation") or {}).get("cost", "kinetic_energy")
    uses = {"actuator_work": "the actuators' work" if act is not None else "",
            "kinetic_energy": "eq. 3.11's" if ke is not None else "",
            "joint_work": "the joints' work alone",
            "absolute_power": "the absolute power" if ab is not None else "",
            "absolute_power_ankle": "the absolute power with the ankle actuated" if ank is not None else ""
            }.get(cost, "")
    return "work per stride: " + ", ".join(parts) + (f"; the CoT uses {uses}" if uses else "")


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


__all__ = [
    "BACK_COLOURS",
    "BODY_ORDER",
    "PHASE_CODES",
    "TRANSITION_COLOURS",
    "TRANSITION_LABELS",
    "TRANSITION_NAMES",
    "gait_title",
    "plot_cot_map",
    "plot_energy",
    "plot_ground_forces",
    "plot_stick_figures",
    "plot_work_shares",
    "save_gait_figures",
    "transition_times",
    "vertical_momentum",
    "work_text",
]
