"""The decision vector of a gait (§3.2.3), its names, bounds and the built-in seeds.

Layout (thesis coordinates, radians and metres)::

    [angles of waypoint 1b | 2 | 3 | 4 | 1a | foot_front]          26 (rigid) / 31 (articulated)
    [... | timing.T2, timing.T4, timing.v_extended]                + 3 with timing="free" (default)
    [... | torque.hip_rear, torque.hip_front]                     + 2 with optimised stance torques

A waypoint's angles are the thesis coordinates after (x, z): ``theta, alpha1..alpha4`` (rigid)
or ``theta1, theta2, alpha1..alpha4`` (articulated). Waypoints: ``1b`` the top of the extended
flight (start of 1b), ``2`` front touchdown, ``3`` front lift-off, ``4`` rear touchdown, ``1a``
rear lift-off. ``foot_front`` is the forward distance (m) from the centre of mass at the
apex to the front foot's ground point. The stance torques are the constant haunch torque in
rear stance and shoulder torque in front stance (N*m, thesis sign; |G| <= 60, §3.1.9).
With free timing (:mod:`pinospine.formulation`) ``timing.T2`` and ``timing.T4`` are the front
and rear stance durations (s) and ``timing.v_extended`` the forward speed of the centre of
mass in the extended flight (m/s); the gathered flight takes up the rest of the period.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import cache
from importlib import resources

import numpy as np

from . import _checks
from .cycle import WAYPOINTS
from .errors import PinospineError

TORQUE_NAMES = ("torque.hip_rear", "torque.hip_front")
TIMING_NAMES = ("timing.T2", "timing.T4", "timing.v_extended")
TORQUE_LIMIT = 60.0  # N*m (§3.1.9); a derived robot's at dynamic similarity (constraints.physical_limits)
# §3.1.9: haunch 60 N*m in rear stance, shoulder 45 N*m in front stance, "propulsive": the leg
# sweeps backwards relative to the torso in stance (alpha2, alpha3 decrease), so a torque that
# does positive work on it is negative in the counter-clockwise thesis convention.
DEFAULT_TORQUES = {"hip_rear": -60.0, "hip_front": -45.0}


def _timing(timing) -> str:
    """``"free"`` or ``"mean_speed"`` from a timing name or a Formulation."""
    t = getattr(timing, "timing", timing)
    return _checks.choice("timing", t, ("free", "mean_speed"))


def decision_names(model, with_torques: bool = False, timing="free") -> tuple[str, ...]:
    """Names of the decision variables, e.g. ``("1b.theta", ..., "foot_front", "timing.T2", ...)``
    (``timing``: ``"free"``, ``"mean_speed"`` or a :class:`~pinospine.formulation.Formulation`)."""
    angles = model.coordinates[2:]
    names = [f"{w}.{c}" for w in WAYPOINTS for c in angles] + ["foot_front"]
    if _timing(timing) == "free":
        names += list(TIMING_NAMES)
    if with_torques:
        names += list(TORQUE_NAMES)
    return tuple(names)


def decision_size(model, with_torques: bool = False, timing="mean_speed") -> int:
    """Length of the decision vector (note: the default here is the mean-speed layout, the
    angles and the foot plant only; pass ``timing`` for the free-timing one)."""
    return 5 * (model.n - 2) + 1 + (3 if _timing(timing) == "free" else 0) + (2 if with_torques else 0)


@dataclass(frozen=True)
class Decision:
    """A decision vector split into its parts (thesis coordinates; rad, m, s, m/s, N*m).

    ``timing`` is ``(T2, T4, v_extended)`` with free timing, else None; ``torques`` is
    ``{"hip_rear", "hip_front"}`` when the vector carries them, else None."""

    angles: dict[str, np.ndarray]
    foot_front: float
    timing: tuple[float, float, float] | None
    torques: dict[str, float] | None


def split(model, x, timing="free") -> Decision:
    """Split decision vector ``x`` of ``model`` laid out for ``timing``.

    Raises :class:`PinospineError` for a vector of the wrong length, with non-finite values or
    with non-positive timing values.
    """
    t = _timing(timing)
    base = decision_size(model, timing=t)
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PinospineError(f"x must be a sequence of numbers, got {x!r}") from exc
    if arr.ndim != 1 or len(arr) not in (base, base + 2):
        raise PinospineError(f"x must have {base} values (or {base + 2} with the two stance torques) for the "
                             f"{model.kind} model with {t} timing; got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise PinospineError(f"x must be finite; non-finite at {np.flatnonzero(~np.isfinite(arr)).tolist()}")
    k = model.n - 2
    angles = {w: arr[i * k:(i + 1) * k].copy() for i, w in enumerate(WAYPOINTS)}
    timing_values = None
    if t == "free":
        timing_values = tuple(float(v) for v in arr[5 * k + 1:5 * k + 4])
        bad = [n for n, v in zip(TIMING_NAMES, timing_values, strict=True) if not v > 0.0]
        if bad:
            raise PinospineError(f"x: {', '.join(bad)} must be positive (s, s, m/s); got "
                                 f"{dict(zip(TIMING_NAMES, timing_values, strict=True))}")
    torques = None
    if len(arr) == base + 2:
        torques = {"hip_rear": float(arr[base]), "hip_front": float(arr[base + 1])}
    return Decision(angles, float(arr[5 * k]), timing_values, torques)


def split_decision(model, x) -> tuple[dict[str, np.ndarray], float, dict[str, float] | None]:
    """``(angles per waypoint, foot_front, torques or None)`` of a mean-speed-layout decision
    vector (:func:`split` for any layout).

    Raises :class:`PinospineError` for a vector of the wrong length or with non-finite values.
    """
    d = split(model, x, "mean_speed")
    return d.angles, d.foot_front, d.torques


def mean_speed_timing(model, speed: float, stride_frequency: float, x) -> tuple[float, float, float]:
    """``(T2, T4, v_extended)`` that reproduce the mean-speed timing of the waypoints and foot
    plant of ``x`` (either layout: its first ``5 (n - 2) + 1`` values): each stance lasts its
    centre-of-mass travel at the mean speed and the extended flight moves at the mean speed."""
    from .geometry import stride_geometry

    k = model.n - 2
    arr = np.asarray(x, dtype=float)
    angles = {w: arr[i * k:(i + 1) * k] for i, w in enumerate(WAYPOINTS)}
    geo = stride_geometry(model, speed, stride_frequency, angles, float(arr[5 * k]))
    return float(geo.durations["2"]), float(geo.durations["4"]), float(speed)


def with_timing(model, speed: float, stride_frequency: float, x, timing="free", values=None) -> np.ndarray:
    """``x`` (either layout, with or without the torques) converted to the layout of
    ``timing``: the timing values ``values`` (default: :func:`mean_speed_timing`) inserted
    after the foot plant, or removed for ``"mean_speed"``."""
    arr = np.asarray(x, dtype=float)
    k = model.n - 2
    head = arr[:5 * k + 1]
    legacy = decision_size(model)
    rest = arr[legacy:]
    if len(arr) in (legacy + 3, legacy + 5):  # already free-layout
        current, rest = arr[legacy:legacy + 3], arr[legacy + 3:]
    elif len(arr) in (legacy, legacy + 2):
        current = None
    else:
        raise PinospineError(f"x has {len(arr)} values, not a decision vector of the {model.kind} model")
    if _timing(timing) == "mean_speed":
        return np.concatenate([head, rest])
    if values is None:
        values = current if current is not None else mean_speed_timing(model, speed, stride_frequency, head)
    return np.concatenate([head, np.asarray(values, dtype=float), rest])


def _seed_angles(model, anatomical_knees: bool = True) -> dict[str, list[float]]:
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
    if anatomical_knees:
        # The fore knee points back, as an elbow does (the joint ranges' knee direction): where
        # the seed above has the lower fore segment behind the upper one, the two swap. Both
        # segments are 0.3 m long, so the foot stays where it was.
        legs = {w: (a1, a2, min(a3, a4), max(a3, a4)) for w, (a1, a2, a3, a4) in legs.items()}
    torso = [0.0] if model.kind == "rigid" else [0.0, 0.0]
    return {w: torso + list(v) for w, v in legs.items()}


def default_seed(model, speed: float | None = None, stride_frequency: float | None = None,
                 extended_share: float = 0.5, with_torques: bool = False, timing="free",
                 anatomical_knees: bool = True) -> np.ndarray:
    """The built-in symmetric seed (§3.2.3) at ``speed`` and ``stride_frequency``.

    The front foot plant is placed so that the extended flight (1a + 1b) takes
    ``extended_share`` of the stride's flight time. Default speed 7.5 m/s and stride
    frequency 1.5 /s (rigid), 3.0 /s (articulated); for a model derived from a real quadruped
    (docs/robots.md) both scaled by Froude number (:func:`pinospine.robots.froude_scale`), and
    the stance torques by ``M g L`` (:func:`pinospine.robots.torque_scale`, within the +-60
    N*m bound). With free ``timing`` the timing values are those that reproduce the
    mean-speed timing (:func:`mean_speed_timing`), so the seed is the same stride either way.
    ``anatomical_knees``: the fore knee points back at every waypoint (the default joint
    ranges' knee direction); False gives the seed the project used before joint ranges
    existed, whose fore knee points forward at 1b, 2 and 3.
    """
    from .robots import froude_scale, scaled

    s = froude_scale(model)  # 1.0 for the built-in models
    speed = _checks.positive("speed", scaled((7.5,), s)[0] if speed is None else speed)
    if stride_frequency is None:
        stride_frequency = scaled((1.5 if model.kind == "rigid" else 3.0,), 1.0 / s)[0]
    sf = _checks.positive("stride_frequency", stride_frequency)
    angles = {w: np.deg2rad(v) for w, v in _seed_angles(model, anatomical_knees).items()}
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
    if _timing(timing) == "free":
        x = with_timing(model, speed, sf, x)
    if with_torques:
        t = default_torques(model)
        x = np.concatenate([x, [t["hip_rear"], t["hip_front"]]])
    return x


def default_torques(model) -> dict[str, float]:
    """:data:`DEFAULT_TORQUES` for ``model``: unchanged for the built-in models; for a model
    derived from a real quadruped scaled by ``M g L`` (:func:`pinospine.robots.torque_scale`)
    within the model's torque bound (:func:`pinospine.constraints.physical_limits`)."""
    from .robots import torque_scale

    k = torque_scale(model)
    if k == 1.0:
        return dict(DEFAULT_TORQUES)
    limit = torque_limit(model)
    return {j: float(min(max(v * k, -limit), limit)) for j, v in DEFAULT_TORQUES.items()}


def torque_limit(model) -> float:
    """The bound on ``model``'s stance hip torques (N*m): :data:`TORQUE_LIMIT`, or a derived
    robot's at dynamic similarity (:func:`pinospine.constraints.physical_limits`)."""
    from .constraints import physical_limits

    return physical_limits(model).torque


def decision_bounds(model, seed, angle_range_deg: float = 40.0, foot_range: float | None = None,
                    stride_length: float | None = None, timing_range: float = 0.5) -> list[tuple[float, float]]:
    """Box bounds around ``seed``: +-``angle_range_deg`` on every angle, the front foot plant
    within +-``foot_range`` m (default 0.5 m) and inside ``(0, stride_length)`` when given,
    torques within the model's bound (+-60 N*m; :func:`torque_limit`). A free-timing seed (its
    layout is told by its length) also bounds its stance durations within a factor
    ``1 + timing_range`` of the seed's and the extended flight's speed within
    +-``timing_range / 2`` of it (relative)."""
    seed = np.asarray(seed, dtype=float)
    legacy = decision_size(model)
    if len(seed) in (legacy, legacy + 2):
        base, n_timing = legacy, 0
    elif len(seed) in (legacy + 3, legacy + 5):
        base, n_timing = legacy + 3, 3
    else:
        raise PinospineError(f"seed must have {legacy} or {legacy + 2} values (mean-speed timing) or {legacy + 3} "
                             f"or {legacy + 5} (free timing), got {len(seed)}")
    r = math.radians(_checks.positive("angle_range_deg", angle_range_deg))
    fr = 0.5 if foot_range is None else _checks.positive("foot_range", foot_range)
    bounds = [(float(v - r), float(v + r)) for v in seed[:legacy - 1]]
    lo, hi = seed[legacy - 1] - fr, seed[legacy - 1] + fr
    if stride_length is not None:
        lo, hi = max(lo, 0.0), min(hi, stride_length)
    bounds.append((float(lo), float(hi)))
    if n_timing:
        tr = _checks.positive("timing_range", timing_range)
        t2, t4, ve = seed[legacy:legacy + 3]
        bounds += [(float(t2 / (1 + tr)), float(t2 * (1 + tr))), (float(t4 / (1 + tr)), float(t4 * (1 + tr))),
                   (float(max(ve * (1 - 0.5 * tr), 0.1 * ve)), float(ve * (1 + 0.5 * tr)))]
    limit = torque_limit(model)
    for v in seed[base:]:
        bounds.append((-limit, limit) if abs(v) <= limit else (float(v), float(v)))
    return bounds


@cache
def _library() -> tuple[dict, ...]:
    text = (resources.files("pinospine") / "data" / "seeds.json").read_text()
    return tuple(json.loads(text)["seeds"])


def seed_library(model, formulation=None) -> list[dict]:
    """Shipped seeds of ``model``'s kind: ``{"speed", "stride_frequency", "decision",
    "formulation", ...}`` (an entry without a ``formulation`` was found under
    :data:`pinospine.formulation.LEGACY`). ``formulation`` (None: every entry) keeps the
    entries found under that formulation, or every entry when there is none.

    They are decision vectors found by the project's own exploration (docs/seeding.md), with
    the torques, in the mean-speed layout or (entries of a free-timing formulation) the free
    one (:func:`with_timing` converts); ``tests/test_seeds.py`` re-evaluates every one from
    scratch.
    """
    from .formulation import LEGACY
    from .formulation import formulation as make_formulation

    entries = [dict(e, decision=np.array(e["decision"], dtype=float),
                    formulation=make_formulation(e.get("formulation", LEGACY)))
               for e in _library() if e["model"] == model.kind
               and len(e["decision"]) in (decision_size(model, True), decision_size(model, True, "free"))]
    entries = [_froude_scaled(model, e) for e in entries]
    if formulation is not None:
        form = make_formulation(formulation)
        same = [e for e in entries if e["formulation"] == form]
        entries = same or entries
    return entries


def _froude_scaled(model, entry: dict) -> dict:
    """A shipped seed entry as the same gait at equal Froude number on ``model``: for a model
    derived from a real quadruped (docs/robots.md; ``s = sqrt(L / 0.6 m)``) speeds times ``s``,
    stride frequency divided by it, the foot plant times ``s^2`` (lengths), stance durations and
    the extended flight's speed times ``s``, torques times ``M g L / (24 kg g 0.6 m)`` within the
    bound; the angles unchanged. The built-in models' entries are returned as they are."""
    from .robots import froude_scale, torque_scale

    s, k = froude_scale(model), torque_scale(model)
    if s == 1.0 and k == 1.0:
        return entry
    x = entry["decision"].copy()
    legacy = decision_size(model)
    x[legacy - 1] *= s * s
    if len(x) == legacy + 5:  # free timing: T2, T4 (s) and v_extended (m/s)
        x[legacy:legacy + 3] *= s
    x[-2:] = np.clip(x[-2:] * k, -torque_limit(model), torque_limit(model))
    return dict(entry, decision=x, speed=round(entry["speed"] * s, 6),
                stride_frequency=round(entry["stride_frequency"] / s, 6))


def library_entries(model, speed: float, stride_frequency: float, formulation=None) -> list[dict]:
    """The shipped seed entries (:func:`seed_library`) at the grid point nearest to ``(speed,
    stride_frequency)``."""
    entries = seed_library(model, formulation)
    if not entries:
        return []

    def dist(e):
        return ((e["speed"] - speed) / 0.5) ** 2 + ((e["stride_frequency"] - stride_frequency) / 0.3) ** 2

    d0 = min(dist(e) for e in entries)
    return [e for e in entries if dist(e) <= d0 + 1e-12]


def library_seeds(model, speed: float, stride_frequency: float, formulation=None) -> list[np.ndarray]:
    """The decision vectors of :func:`library_entries`."""
    return [e["decision"].copy() for e in library_entries(model, speed, stride_frequency, formulation)]


def timed_candidates(model, speed: float, stride_frequency: float, x, timing="free", at=None) -> list[np.ndarray]:
    """Starts for a search at ``(speed, stride_frequency)`` made from decision ``x`` (either
    layout, with or without torques) found at ``at = (speed0, stride_frequency0)`` (None: not
    known), in ``timing``'s layout.

    Mean-speed timing: ``x`` without its timing values. Free timing: the waypoints with the
    mean-speed timing *of this point* (:func:`mean_speed_timing`), and, when ``x`` carries
    timing values, those values carried over — scaled to this speed when ``at`` is known (stance
    durations x ``speed0 / speed``, extended-flight speed x ``speed / speed0``: the same
    waypoints covered at the new speed), as they are otherwise. Candidates with a non-positive
    or non-finite timing value (a stance whose centre of mass would move backwards) are
    dropped, so the list may be empty."""
    if _timing(timing) == "mean_speed":
        return [with_timing(model, speed, stride_frequency, x, "mean_speed")]
    arr = np.asarray(x, dtype=float)
    legacy = decision_size(model)
    out = [with_timing(model, speed, stride_frequency, with_timing(model, speed, stride_frequency, arr, "mean_speed"))]
    if len(arr) in (legacy + 3, legacy + 5):
        t2, t4, ve = arr[legacy:legacy + 3]
        if at is not None and at[0] > 0:
            r = float(at[0]) / float(speed)
            t2, t4, ve = t2 * r, t4 * r, ve / r
        carried = with_timing(model, speed, stride_frequency, arr, "free", values=(t2, t4, ve))
        if not np.allclose(carried[legacy:legacy + 3], out[0][legacy:legacy + 3], rtol=1e-12, atol=0.0):
            out.append(carried)
    return [c for c in out if np.all(np.isfinite(c[legacy:legacy + 3])) and np.all(c[legacy:legacy + 3] > 0.0)]
