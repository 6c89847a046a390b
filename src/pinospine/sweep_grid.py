"""The sweep's grid: the dissertation's speeds and stride frequencies (the presets and their
budget ladders), the models' reference points (Froude-scaled for a derived robot,
docs/robots.md), grid specs on the command line, and the points in the order a sweep takes
them (:func:`grid`, nearest-first from the reference point). :mod:`pinospine.sweep` runs them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import PinospineError
from .models import BUILTIN_MODELS
from .robots import froude_scale, parse_name, scaled
from .store import key

REFERENCE = {"rigid": (7.5, 1.5), "articulated": (7.5, 3.0)}
MAX_POINTS = 1000  # a larger grid needs allow_large=True
PAPER_SPEEDS = tuple(np.round(np.arange(6.0, 9.0 + 1e-9, 0.5), 6))
PAPER_FREQUENCIES = {"rigid": tuple(np.round(np.arange(0.9, 3.0 + 1e-9, 0.3), 6)),
                     "articulated": tuple(np.round(np.arange(2.2, 4.5 + 1e-9, 0.23), 6))}
# budgets: the per-point ladder (docs/search.md, "Coverage"); fallback: a constructive seed on
# the last rung of a point with no feasible neighbour
PRESETS = {
    "quick": {"speeds": (7.5,), "frequencies": {"rigid": (1.5, 2.1), "articulated": (3.0, 3.6)},
              "budgets": ("quick",)},
    "standard": {"speeds": PAPER_SPEEDS, "frequencies": PAPER_FREQUENCIES, "budgets": ("quick", "standard"),
                 "fallback": True},
    # the paper preset's quality comes from the local refinement every search ends with (the
    # default), not from a larger first annealing: quick annealing + refinement reaches the best
    # CoT found at a convergence point in 33 of 36 searches, the standard annealing alone in none
    # (docs/search.md); so it starts at quick and escalates further than the standard preset
    # while a point stays infeasible
    "paper": {"speeds": PAPER_SPEEDS, "frequencies": PAPER_FREQUENCIES, "budgets": ("quick", "standard", "paper"),
              "fallback": True},
}


def parse_grid(text: str, name: str) -> tuple[float, ...]:
    """``"6:9:0.5"`` (start:stop:step, inclusive) or ``"7.0,7.5"`` -> tuple of positive floats."""
    text = str(text).strip()
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3 or parts[2] <= 0 or parts[1] < parts[0]:
                raise ValueError
            values = np.arange(parts[0], parts[1] + parts[2] * 1e-6, parts[2])
        else:
            values = [float(p) for p in text.split(",") if p.strip()]
    except ValueError as exc:
        raise PinospineError(f"{name} must be 'start:stop:step' or a comma list of numbers, got {text!r}") from exc
    values = tuple(round(float(v), 6) for v in values)
    if not values or any(not math.isfinite(v) or v <= 0 for v in values):
        raise PinospineError(f"{name} must be positive finite numbers, got {text!r}")
    return values


@dataclass(frozen=True)
class SweepPoint:
    model: str
    speed: float
    stride_frequency: float


def grid(models, speeds=None, stride_frequencies=None, preset: str = "quick") -> list[SweepPoint]:
    """The sweep's points, per model nearest-first from its reference point."""
    if preset not in PRESETS:
        raise PinospineError(f"preset must be one of {', '.join(PRESETS)}; got {preset!r}")
    p = PRESETS[preset]
    points = []
    for mname in models:
        scale = _scale(mname)  # 1.0 for the built-in models
        sp = tuple(speeds) if speeds is not None else scaled(p["speeds"], scale)
        if isinstance(stride_frequencies, dict):  # per model
            fr = tuple(stride_frequencies[mname])
        else:
            fr = (tuple(stride_frequencies) if stride_frequencies is not None
                  else scaled(p["frequencies"][_kind(mname)], 1.0 / scale))
        ref = reference(mname)
        pts = [SweepPoint(mname, key(s), key(f)) for s in sp for f in fr]
        pts.sort(key=lambda q: (abs(q.speed - ref[0]) / 0.5) ** 2 + (abs(q.stride_frequency - ref[1]) / 0.3) ** 2)
        points += pts
    return points


def _kind(name: str) -> str:
    if name in BUILTIN_MODELS:
        return name
    derived = parse_name(name)
    return "articulated" if derived is not None and derived[1] else "rigid"


def _scale(name: str) -> float:
    """The Froude scale of a derived robot model's grid (docs/robots.md); 1.0 for the built-in models."""
    return 1.0 if name in BUILTIN_MODELS else froude_scale(name)


def reference(name: str) -> tuple[float, float]:
    """A model's reference point: :data:`REFERENCE`, scaled by Froude number for a model derived
    from a real quadruped (:func:`pinospine.robots.froude_scale`)."""
    ref = REFERENCE.get(_kind(name), (7.5, 2.0))
    s = _scale(name)
    return ref if s == 1.0 else (scaled(ref[:1], s)[0], scaled(ref[1:], 1.0 / s)[0])


__all__ = ["MAX_POINTS", "PAPER_FREQUENCIES", "PAPER_SPEEDS", "PRESETS", "REFERENCE", "SweepPoint", "grid",
           "parse_grid", "reference"]
