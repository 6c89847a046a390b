"""Figures of a gait and of a sweep (matplotlib, headless-safe).

Every figure is drawn from a :class:`~pinospine.gait.GaitResult` or from its JSON document
(:func:`~pinospine.gait.load_gait`) and from results-store rows, so anything plotted can be
re-checked from the stored data. Functions return a ``matplotlib.figure.Figure``;
:func:`save_gait_figures` writes the standard set as PNG.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .cycle import PHASE_LABELS, TRANSITION_LABELS
from .documents import gait_document
from .models import load_model


def _figure(*args, **kwargs):
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo"):
        try:
            matplotlib.use("Agg")
        except Exception:  # noqa: BLE001 - keep whatever backend is active
            pass
    import matplotlib.pyplot as plt

    return plt.subplots(*args, **kwargs)


def _phase_series(doc):
    """(label, kind, t0, trajectory dict) for every phase that has a trajectory."""
    t0 = 0.0
    for p in doc["phases"]:
        if "trajectory" in p:
            yield p["label"], p["kind"], t0, p["trajectory"]
        t0 += p["duration"]


def plot_ground_forces(gait):
    """Stance ground force on the foot (N) against time in the stride (cf. Figs. 3.7-3.12)."""
    doc = gait_document(gait)
    fig, ax = _figure(figsize=(8, 4))
    for _label, kind, t0, tr in _phase_series(doc):
        if tr.get("ground_force") is None:
            continue
        t = t0 + np.asarray(tr["t"])
        f = np.asarray(tr["ground_force"])
        name = "front stance (2)" if kind == "front_stance" else "rear stance (4)"
        ax.plot(t, f[:, 1], label=f"{name} Fz")
        ax.plot(t, f[:, 0], "--", label=f"{name} Fx")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("time from the apex (s)")
    ax.set_ylabel("ground force on the foot (N)")
    ax.set_title(f"{doc['model']} {doc['speed']:g} m/s, {doc['stride_frequency']:g} strides/s")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _model_figure(gait, figsize):
    """(document, model or None for a non-built-in model, figure, axes)."""
    doc = gait_document(gait)
    m = load_model(doc["model"]) if doc["model"] in ("rigid", "articulated") else None
    fig, ax = _figure(figsize=figsize)
    return doc, m, fig, ax


def plot_energy(gait):
    """Kinetic, potential and total energy through the stride; transitions marked."""
    doc, m, fig, ax = _model_figure(gait, (8, 4))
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
        ax.axvline(t[-1], color="0.8", lw=0.5)
        ax.text(t[0], (ke + pe).max(), label, fontsize=8, va="bottom")
    ax.set_xlabel("time from the apex (s)")
    ax.set_ylabel("energy (J)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_work_shares(gait):
    """Share of each transition and stance in the total work (eq. 3.11; the fractional-energy charts)."""
    doc = gait_document(gait)
    parts = (doc.get("metrics") or {}).get("work_parts") or {}
    labels = [lab for lab in ("41a", "1a1b", "1b2", "2", "23", "34", "4") if lab in parts]
    values = np.array([parts[lab] for lab in labels])
    fig, ax = _figure(figsize=(6, 4))
    if values.sum() > 0:
        ax.bar(labels, values / values.sum(), color=["C3" if lab in ("2", "4") else "C0" for lab in labels])
    ax.set_ylabel("share of total work")
    work, cot = doc["total_work"], doc["cost_of_transport"]
    ax.set_title(f"total work {work if work is not None else float('nan'):.1f} J, "
                 f"CoT {cot if cot is not None else float('nan'):.3f}")
    fig.tight_layout()
    return fig


def plot_stick_figures(gait):
    """The body at the start of every phase (cf. Figs. 4.1 and 4.13)."""
    doc, m, fig, ax = _model_figure(gait, (10, 3))
    if m is None:
        return fig
    order = ["hip_rear", "knee_rear", "foot_rear"]
    front = ["hip_front", "knee_front", "foot_front"]
    for i, p in enumerate(doc["phases"]):
        pts = m.points(np.asarray(p["q0"]))
        c = f"C{i}"
        torso = [pts["hip_rear"], pts["base"], pts["hip_front"]]
        for chain in (torso, [pts[k] for k in order], [pts[k] for k in front]):
            xy = np.array(chain)
            ax.plot(xy[:, 0], xy[:, 1], "-o", color=c, ms=2, lw=1.5)
        ax.text(pts["base"][0], pts["base"][1] + 0.08, p["label"], color=c, ha="center", fontsize=8)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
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


__all__ = ["TRANSITION_LABELS", "plot_cot_map", "plot_energy", "plot_ground_forces", "plot_stick_figures",
           "plot_work_shares", "save_gait_figures"]
