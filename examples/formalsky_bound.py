"""Draw the vertical ground force of Formal'sky's 1.2 m/s bound (§3.1.5-3.1.6, Figs. 3.7-3.12).

Usage: python examples/formalsky_bound.py [out.png]
"""

from __future__ import annotations

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from pinospine.reference_cases import formalsky_bound  # noqa: E402


def main(path: str = "formalsky_bound.png") -> None:
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, kind in zip(axes, ("rigid", "articulated"), strict=True):
        t0 = 0.0
        for stance in formalsky_bound(kind, 1.2):
            tr = stance.trajectory
            ax.plot(t0 + tr.t, tr.ground_force[:, 1], label=f"{stance.phase.replace('_', ' ')} Fz")
            ax.plot(t0 + tr.t, tr.ground_force[:, 0], "--", label=f"{stance.phase.replace('_', ' ')} Fx")
            t0 += tr.duration
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_title(f"{kind} model, 1.2 m/s bound (passive stances)")
        ax.set_xlabel("time (s)")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("ground force on the stance foot (N)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print("wrote", path)


if __name__ == "__main__":
    main(*sys.argv[1:])
