"""The decision vector of a gait (§3.2.3), its names, bounds and the built-in seeds.

Layout (thesis coordinates, radians and metres)::

    [angles of waypoint 1b | 2 | 3 | 4 | 1a | foot_front]          26 (rigid) / 31 (articulated)
    [... | torque.hip_rear, torque.hip_front]                     + 2 with optimised stance torques

A waypoint's angles are the thesis coordinates after (x, z): ``theta, alpha1..alpha4`` (rigid)
or ``theta1, theta2, alpha1..alpha4`` (articulated). Waypoints: ``1b`` the top of the extended
flight (start of 1b), ``2`` front touchdown, ``3`` front lift-off, ``4`` rear touchdown, ``1a``
rear lift-off. ``foot_front`` is the forward distance (m) from the centre of mass at the
apex to the front foot's ground point. The stance torques are the constant haunch torque in
rear stance and shoulder torque in front stance (N*m, thesis sign; |G| <= 60, §3.1.9).
"""

from __future__ import annotations

import json
import math
from functools import cache
from importlib import resources

import numpy as np

from . import _checks
from .cycle import WAYPOINTS
from .errors import PinospineError

TORQUE_NAMES = ("torque.hip_rear", "torque.hip_front")
TORQUE_LIMIT = 60.0  # N*m (§3.1.9)
# §3.1.9: haunch 60 N*m in rear stance, shoulder 45 N*m in front stance, "propulsive": the leg
# sweeps backwards relative to the torso in stance (alpha2, alpha3 decrease), so a torque that
# does positive work on it is negative in the counter-clockwise thesis convention.
DEFAULT_TORQUES = {"hip_rear": -60.0, "hip_front": -45.0}


def decision_names(model, with_torques: bool = False) -> tuple[str, ...]:
    """Names of the decision variables, e.g. ``("1b.theta", ..., "foot_front")``."""
    angles = model.coordinates[2:]
    names = [f"{w}.{c}" for w in WAYPOINTS for c in angles] + ["foot_front"]
    if with_torques:
        names += list(TORQUE_NAMES)
    return tuple(names)


def decision_size(model, with_torques: bool = False) -> int:
    return 5 * (model.n - 2) + 1 + (2 if with_torques else 0)


def split_decision(model, x) -> tuple[dict[str, np.ndarray], float, dict[str, float] | None]:
    """``(angles per waypoint, foot_front, torques or None)`` of a decision vector.

    Raises :class:`PinospineError` for a vector of the wrong length or with non-finite values.
    """
    base = decision_size(model)
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PinospineError(f"x must be a sequence of numbers, got {x!r}") from exc
    if arr.ndim != 1 or len(arr) not in (base, base + 2):
        raise PinospineError(f"x must have {base} values (or {base + 2} with the two stance torques) for the "
                             f"{model.kind} model; got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise PinospineError(f"x must be finite; non-finite at {np.flatnonzero(~np.isfinite(arr)).tolist()}")
    k = model.n - 2
    angles = {w: arr[i * k:(i + 1) * k].copy() for i, w in enumerate(WAYPOINTS)}
    torques = None
    if len(arr) == base + 2:
        torques = {"hip_rear": float(arr[base]), "hip_front": float(arr[base + 1])}
    return angles, float(arr[5 * k]), torques


def _seed_angles(model) -> dict[str, list[float]]:
    """Symmetric, Hildebrand-like waypoint angles (degrees): the front stance mirrors the rear
    stance, legs reach out in the extended flight and tuck under the body in the gathered one."""
    # (alpha1 lower hind, alpha2 upper hind, alpha3 upper fore, alpha4 lower fore), CCW positive.
    # Stance legs sweep Formal'sky's symmetric arc (Table 3.2: touchdown (20, 10) deg, lift-off
    # (-10, -20) deg, upper/lower); swing legs are folded so their feet stay >= 5 cm above the
    # ground at every waypoint.
    legs = {
        "1b": (-45.0, -30.0, 35.0, 25.0),  # apex of the extended flight: hind back, fore forward
        "2": (-45.0, -20.0, 20.0, 10.0),   # front touchdown: fore leg ahead, hind leg swinging forward
        "3": (-45.0, 5.0, -10.0, -20.0),   # front lift-off: fore leg behind, hind leg under the body
        "4": (10.0, 20.0, 0.0, 45.0),      # rear touchdown: hind leg ahead, fore leg tucked
        "1a": (-20.0, -10.0, 25.0, 45.0),  # rear lift-off: hind leg behind, fore leg reaching forward
    }
    torso = [0.0] if model.kind == "rigid" else [0.0, 0.0]
    return {w: torso + list(v) for w, v in legs.items()}


def default_seed(model, speed: float = 7.5, stride_frequency: float | None = None,
                 extended_share: float = 0.5, with_torques: bool = False) -> np.ndarray:
    """The built-in symmetric seed (§3.2.3) at ``speed`` and ``stride_frequency``.

    The front foot plant is placed so that the extended flight (1a + 1b) takes
    ``extended_share`` of the stride's flight time. Default stride frequency: 1.5 /s (rigid),
    3.0 /s (articulated).
    """
    speed = _checks.positive("speed", speed)
    if stride_frequency is None:
        stride_frequency = 1.5 if model.kind == "rigid" else 3.0
    sf = _checks.positive("stride_frequency", stride_frequency)
    angles = {w: np.deg2rad(v) for w, v in _seed_angles(model).items()}
    sl = speed / sf
    # centre-of-mass travel over each stance, from the kinematics of its two waypoints
    def com_rel_foot(a, foot):
        q = np.concatenate([[0.0, 0.0], a])
        return model.com(q)[0] - model.feet(q)[foot][0]

    d2 = com_rel_foot(angles["3"], "front") - com_rel_foot(angles["2"], "front")
    d4 = com_rel_foot(angles["1a"], "rear") - com_rel_foot(angles["4"], "rear")
    flight = max(sl - d2 - d4, 0.1 * sl)
    com_x2 = 0.5 * extended_share * flight  # 1b covers half the extended flight
    foot_front = com_x2 - com_rel_foot(angles["2"], "front")
    x = np.concatenate([angles[w] for w in WAYPOINTS] + [[foot_front]])
    if with_torques:
        x = np.concatenate([x, [DEFAULT_TORQUES["hip_rear"], DEFAULT_TORQUES["hip_front"]]])
    return x


def decision_bounds(model, seed, angle_range_deg: float = 40.0, foot_range: float | None = None,
                    stride_length: float | None = None) -> list[tuple[float, float]]:
    """Box bounds around ``seed``: +-``angle_range_deg`` on every angle, the front foot plant
    within +-``foot_range`` m (default 0.5 m) and inside ``(0, stride_length)`` when given,
    torques within +-60 N*m."""
    seed = np.asarray(seed, dtype=float)
    base = decision_size(model)
    if len(seed) not in (base, base + 2):
        raise PinospineError(f"seed must have {base} or {base + 2} values, got {len(seed)}")
    r = math.radians(_checks.positive("angle_range_deg", angle_range_deg))
    fr = 0.5 if foot_range is None else _checks.positive("foot_range", foot_range)
    bounds = [(float(v - r), float(v + r)) for v in seed[:base - 1]]
    lo, hi = seed[base - 1] - fr, seed[base - 1] + fr
    if stride_length is not None:
        lo, hi = max(lo, 0.0), min(hi, stride_length)
    bounds.append((float(lo), float(hi)))
    for v in seed[base:]:
        bounds.append((-TORQUE_LIMIT, TORQUE_LIMIT) if abs(v) <= TORQUE_LIMIT else (float(v), float(v)))
    return bounds


@cache
def _library() -> tuple[dict, ...]:
    text = (resources.files("pinospine") / "data" / "seeds.json").read_text()
    return tuple(json.loads(text)["seeds"])


def seed_library(model) -> list[dict]:
    """Shipped seeds of ``model``'s kind: ``{"speed", "stride_frequency", "decision", ...}``.

    They are decision vectors found by the project's own exploration (docs/seeding.md);
    ``tests/test_seeds.py`` re-evaluates every one from scratch.
    """
    return [dict(e, decision=np.array(e["decision"], dtype=float)) for e in _library()
            if e["model"] == model.kind and len(e["decision"]) == decision_size(model, True)]


def library_seeds(model, speed: float, stride_frequency: float) -> list[np.ndarray]:
    """The shipped seeds at the grid point nearest to ``(speed, stride_frequency)``."""
    entries = seed_library(model)
    if not entries:
        return []

    def dist(e):
        return ((e["speed"] - speed) / 0.5) ** 2 + ((e["stride_frequency"] - stride_frequency) / 0.3) ** 2

    d0 = min(dist(e) for e in entries)
    return [e["decision"].copy() for e in entries if dist(e) <= d0 + 1e-12]


def library_seed(model, speed: float, stride_frequency: float) -> np.ndarray | None:
    """The first shipped seed nearest to ``(speed, stride_frequency)`` (None when there is none)."""
    seeds = library_seeds(model, speed, stride_frequency)
    return seeds[0] if seeds else None
