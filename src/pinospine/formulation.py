"""The modelling choices that could decide the answer, as explicit options (docs/formulation.md,
"Formulation options").

A :class:`Formulation` is the set of choices a stride is evaluated under; every gait records
it (the JSON ``formulation`` object, with exactly these keys), the results store keys its
points by it, and ``evaluate_gait``, ``search_gait`` and ``sweep`` take each as a keyword.

``timing``
    ``"free"`` (default): the stance durations ``T2``, ``T4`` and the extended flight's forward
    speed are decision variables (``timing.T2``, ``timing.T4``, ``timing.v_extended``); the
    period stays exactly ``1/SF`` and the stride exactly ``SL`` (the gathered flight takes up
    the rest of the period). ``"mean_speed"``: every phase lasts its centre-of-mass travel at
    the mean speed (no speed change within the stride is possible).
``torque_mapping``
    ``"physical"`` (default): a hip torque acts between the torso and the thigh only.
    ``"dissertation"``: as Appendix B's ``DgsT``, the stance hip torques and the stance
    transitions' hip impulses also act with ``-G`` on the torso angle (a moment the ground
    never supplies: **not physical**, for measuring how much the dissertation's results
    depend on it).
``joint_limits``
    ``True`` (default): the anatomical ranges of :data:`pinospine.constraints.JOINT_RANGES`
    (torso pitch, spine bend, hips, knees and the knee direction of each leg) are constraints
    on every trajectory sample. ``False``: no joint ranges.
``force_limit``
    ``None`` (default): the foot impulse magnitude is reported only; a number (N*s, e.g. the
    50 of §3.1.8.1) makes it a constraint.
``min_stance``
    ``None`` (default): a stance, like every phase, lasts at least 1 ms (``MIN_DURATION``, a
    numerical floor). A number (s) makes each stance (phases 2 and 4) last at least that long
    (the check ``stance_duration``): the model's transitions are impulses, so nothing else in it
    stops a stance from shrinking to that floor, and the study's cheapest gaits do
    (docs/formulation.md, "Shortest stance"). Written to the JSON ``formulation`` object and
    the store key only when given.
``cost``
    What the cost of transport divides by ``m g SL``. ``"absolute_power_ankle"`` (default since
    2026-12-22, afternoon): ``"absolute_power"`` with the ankle impulse an actuator of its own —
    its ``|I| ∫ |rate|`` through each stance transition charged, and the foot force's work charged
    where positive, instead of the two netted as the ground's work: the dissertation's ankle
    impulse is the toe-off of the metatarsophalangeal joint's muscles (§3.1.7.3), and a passive
    ground under a point foot cannot put energy in, so neither channel can pay for the other
    (:func:`pinospine.energetics.absolute_power_ankle`). ``"absolute_power"`` (the default for a
    few hours of 2026-12-22): every
    actuator's ``∫ |power| dt`` over the stride — each joint's impulse at each transition
    integrated through the impulse (its rate moving linearly from before to after, as every
    velocity does while a transition's impulses act), each stance hip torque over its stance —
    summed joint by joint, plus, at a transition whose ground impulses do positive work (a
    lift-off's push), that work, the foot force's and the ankle impulse's netted: the ground is
    passive, so the energy is the actuators' (:func:`pinospine.energetics.absolute_power`). An
    actuator spends energy on negative work too, and the model has no spring or regenerative
    drive that could return it, neither from one joint to another nor from a joint's braking to
    its own re-acceleration.
    ``"actuator_work"`` (the default until 2026-12-22): the same, with each joint impulse booked
    at ``|net work|``, ``|I (rate before + rate after) / 2|``; where an impulse reverses a
    joint's rate it nets the braking against the re-acceleration, as a lossless spring at the
    joint would, and the cheapest gaits found under it do exactly that (docs/formulation.md,
    "The cost of transport's measure"). ``"joint_work"``: ``"actuator_work"`` without the
    ground's share, which an optimiser games (it moves the push-off's energy into the ground's
    impulses; docs/study.md). ``"kinetic_energy"`` (the dissertation's eq. 3.11): the sum of the
    absolute kinetic-energy changes of the five transitions and the two stances; a gait
    optimised under it can make two joints do large equal and opposite works within one
    transition that eq. 3.11 does not see. All five are always reported (metrics
    ``absolute_power_ankle_work``, ``absolute_power_work``, ``actuator_work``,
    ``kinetic_energy_work``, ``joint_work``). The
    JSON ``formulation`` object and the store key write ``cost`` unless it is
    ``"kinetic_energy"``: a formulation object without ``cost`` (every document and stored point
    made before the option existed) means eq. 3.11.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, replace

from .errors import PinospineError

TIMINGS = ("free", "mean_speed")
TORQUE_MAPPINGS = ("physical", "dissertation")
COSTS = ("actuator_work", "kinetic_energy", "joint_work", "absolute_power", "absolute_power_ankle")
KINETIC_ENERGY = "kinetic_energy"  # eq. 3.11; what a formulation dict without "cost" means
KEYS = ("timing", "torque_mapping", "joint_limits", "force_limit", "cost", "min_stance")
MAX_MIN_STANCE = 0.5  # s: the validator's cap (two such stances fill most of the grid's longest, 1.11 s, stride)


@dataclass(frozen=True)
class Formulation:
    """One set of modelling choices (module docstring). Immutable; hashable. A value outside
    the choices raises :class:`~pinospine.PinospineError` (a ``ValueError``) naming them."""

    timing: str = "free"
    torque_mapping: str = "physical"
    joint_limits: bool = True
    force_limit: float | None = None
    cost: str = "absolute_power_ankle"
    min_stance: float | None = None

    def __post_init__(self):
        if self.timing not in TIMINGS:
            raise PinospineError(f"timing must be one of {', '.join(map(repr, TIMINGS))}; got {self.timing!r}")
        if self.torque_mapping not in TORQUE_MAPPINGS:
            raise PinospineError(f"torque_mapping must be one of {', '.join(map(repr, TORQUE_MAPPINGS))}; "
                             f"got {self.torque_mapping!r}")
        if not isinstance(self.joint_limits, bool):
            raise PinospineError(f"joint_limits must be True or False; got {self.joint_limits!r}")
        fl = self.force_limit
        if fl is not None:
            if isinstance(fl, bool) or not isinstance(fl, int | float) or not math.isfinite(fl) or fl <= 0:
                raise PinospineError(f"force_limit must be None or a positive number of N*s; got {fl!r}")
            object.__setattr__(self, "force_limit", float(fl))
        if self.cost not in COSTS:
            raise PinospineError(f"cost must be one of {', '.join(map(repr, COSTS))}; got {self.cost!r}")
        ms = self.min_stance
        if ms is not None:
            if (isinstance(ms, bool) or not isinstance(ms, int | float) or not math.isfinite(ms) or ms <= 0
                    or ms > MAX_MIN_STANCE):
                raise PinospineError(f"min_stance must be None or a duration in s in (0, {MAX_MIN_STANCE:g}]; "
                                     f"got {ms!r}")
            object.__setattr__(self, "min_stance", float(ms))

    @property
    def physical(self) -> bool:
        """False when a non-physical option (the dissertation's torque mapping) is on."""
        return self.torque_mapping == "physical"

    def to_dict(self) -> dict:
        """The choices as a dict (``cost`` only when not eq. 3.11's ``"kinetic_energy"``, which a
        dict without it means)."""
        d = asdict(self)
        if d["cost"] == KINETIC_ENERGY:
            del d["cost"]
        if d["min_stance"] is None:  # (every formulation made before the option: the key is unchanged)
            del d["min_stance"]
        return d

    def key(self) -> str:
        """Canonical text of the choices (the results store's key column)."""
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))

    def label(self) -> str:
        """Short human-readable name, e.g. ``free timing, joint limits, absolute-power CoT`` (non-physical options
        say so)."""
        parts = [f"{self.timing.replace('_', '-')} timing", "joint limits" if self.joint_limits else "no joint limits"]
        if self.torque_mapping != "physical":
            parts.append("dissertation torque mapping (NON-PHYSICAL)")
        if self.force_limit is not None:
            parts.append(f"force limit {self.force_limit:g} N*s")
        if self.min_stance is not None:
            parts.append(f"stances >= {1e3 * self.min_stance:g} ms")
        if self.cost == KINETIC_ENERGY:
            parts.append("eq. 3.11 CoT")
        elif self.cost == "joint_work":
            parts.append("joint-work CoT")
        elif self.cost == "absolute_power":
            parts.append("absolute-power CoT")
        elif self.cost == "absolute_power_ankle":
            parts.append("absolute-power CoT with the ankle actuated")
        elif self.cost == "actuator_work":
            parts.append("actuator-work CoT")
        return ", ".join(parts)


DEFAULT = Formulation()
# What the project computed before the options existed (and what a gait document without a
# ``formulation`` object was evaluated under).
LEGACY = Formulation(timing="mean_speed", torque_mapping="physical", joint_limits=False, force_limit=None,
                     cost=KINETIC_ENERGY)


def formulation(value=None, *, timing=None, torque_mapping=None, joint_limits=None, force_limit=...,
                cost=None, min_stance=...) -> Formulation:
    """A :class:`Formulation` from ``value`` (a Formulation, a dict with its keys, its
    :meth:`~Formulation.key` text, or None for the default) with the keyword options given
    (not None) replacing its fields. Unknown keys or values raise ``PinospineError`` naming
    the choices."""
    if value is None:
        base = DEFAULT
    elif isinstance(value, Formulation):
        base = value
    else:
        if isinstance(value, str):
            try:
                value = json.loads(value)
            except json.JSONDecodeError as exc:
                raise PinospineError(f"formulation: not a formulation ({value!r})") from exc
        if not isinstance(value, dict):
            raise PinospineError(f"formulation must be a Formulation, a dict or None; got {value!r}")
        unknown = set(value) - set(KEYS)
        if unknown:
            raise PinospineError(f"formulation: unknown keys {sorted(unknown)}; expected {', '.join(KEYS)}")
        # (a dict without "cost" was written under eq. 3.11: before the option, or by to_dict)
        base = Formulation(**{"cost": KINETIC_ENERGY, **{k: value[k] for k in KEYS if k in value}})
    changes = {k: v for k, v in (("timing", timing), ("torque_mapping", torque_mapping),
                                 ("joint_limits", joint_limits), ("cost", cost)) if v is not None}
    if force_limit is not ...:
        changes["force_limit"] = force_limit
    if min_stance is not ...:
        changes["min_stance"] = min_stance
    if not changes:
        return base
    return replace(base, **changes)


__all__ = ["COSTS", "DEFAULT", "KINETIC_ENERGY", "Formulation", "KEYS", "LEGACY", "TIMINGS", "TORQUE_MAPPINGS",
           "formulation"]
