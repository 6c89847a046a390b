"""The feasibility constraints of a stride, declared once (docs/formulation.md, "Constraints").

Every constraint a gait can violate is one row of :data:`CONSTRAINTS`: its name, which side
its bound is on, the bound, the tolerance the check allows, the natural scale its excess is
measured in (the violation measure that ranks infeasible gaits), where in the stride it is
checked and the dissertation section it comes from. The checks in :mod:`pinospine.stride`
and :mod:`pinospine.geometry`, the violation measure (:func:`excess`), the gait-selection
objective's step weights (:mod:`pinospine.energetics`) and the table in
``docs/formulation.md`` (:func:`markdown_table`, checked by the test suite) all read it, so a
bound is changed in one place.

A constraint with ``bound=None`` takes its bound from the evaluation's options (the impulse
magnitude bound is enforced only when the user gives ``force_limit``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from ._records import quick_init
from .fixed_points import TOLERANCE as FIXED_POINT_TOLERANCE  # m, rad: a converged fixed point's residual

# Physical bounds (dissertation §3.1.7-3.2.4); the rows below and the SM weights use them.
FRICTION = 0.65  # Coulomb friction coefficient (§3.1.7.2)
ANKLE_IMPULSE_LIMIT = 2.0  # N*m*s, the ankle impulse a point-like foot can take (§3.1.7.3)
IMPULSE_LIMIT = 50.0  # N*s, the foot impulse magnitude of §3.1.8.1 (reported; enforced with force_limit)
TOUCHDOWN_FOOT_SPEED = 0.5  # m/s, front foot horizontal velocity before 1b2 (§3.2.3)
CLOSURE_TOLERANCE = 1e-4  # |dL| / (m v a): the 0.01 % of §3.2.4, relative to the momentum scale
MIN_DURATION = 1e-3  # s, shortest phase
MAX_DURATION = 2.0  # s, longest phase: a stride of the study's grid lasts at most 1/0.9 s
GROUND_TOLERANCE = 1e-6  # m, how far below the ground a swing foot may dip (integration noise)
FOOT_DIRECTION_TOLERANCE = 1e-9  # m/s, vertical foot velocity counted as zero at touchdown / lift-off


@dataclass(frozen=True)
class PhysicalLimits:
    """A model's size-dependent physical bounds (docs/formulation.md, "Physical bounds of a
    derived robot").

    The dissertation's values (``torque`` ±60 N*m §3.1.9, ``ankle_impulse`` 2 N*m*s §3.1.7.3,
    ``touchdown_foot_speed`` 0.5 m/s §3.2.3, ``impulse`` 50 N*s §3.1.8.1) are those of its 24 kg
    dog with 0.6 m legs. A model derived from a real quadruped gets them at *dynamic
    similarity* (Alexander & Jayes 1983, J. Zool. 201: animals at equal Froude number move as
    scaled copies): with ``mass_scale`` = M / 24 kg and ``length_scale`` = L / 0.6 m (L the leg
    length l1 + l2), speeds and times scale by ``length_scale ** 0.5``, forces by ``mass_scale``,
    so torques by ``mass_scale * length_scale``, linear impulses by ``mass_scale *
    length_scale ** 0.5`` and angular impulses by ``mass_scale * length_scale ** 1.5``. A
    scaled robot then faces the same bounds, relative to its weight and size, as the
    dissertation's dog: the comparison isolates proportions, not actuator strength. Friction
    (dimensionless), joint ranges (angles), the closure's relative tolerance and the numerical
    tolerances are the same for every model.

    ``impulse`` is the reference of the reported impulse metrics; the search enforces a foot
    impulse bound only through ``force_limit``, given in N*s by the user, never scaled.
    """

    torque: float  # N*m: stance hip torques and their search bounds
    ankle_impulse: float  # N*m*s
    touchdown_foot_speed: float  # m/s
    impulse: float  # N*s
    mass_scale: float = 1.0
    length_scale: float = 1.0


def _dissertation_limits() -> PhysicalLimits:
    from .decision import TORQUE_LIMIT

    return PhysicalLimits(TORQUE_LIMIT, ANKLE_IMPULSE_LIMIT, TOUCHDOWN_FOOT_SPEED, IMPULSE_LIMIT)


def scaled_limits(mass_scale: float, length_scale: float) -> PhysicalLimits:
    """The dissertation's bounds at dynamic similarity for a body ``mass_scale`` times as heavy
    and ``length_scale`` times as long (see :class:`PhysicalLimits`)."""
    d = _dissertation_limits()
    if mass_scale == 1.0 and length_scale == 1.0:
        return d
    v = math.sqrt(length_scale)
    return PhysicalLimits(torque=d.torque * mass_scale * length_scale,
                          ankle_impulse=d.ankle_impulse * mass_scale * length_scale * v,
                          touchdown_foot_speed=d.touchdown_foot_speed * v, impulse=d.impulse * mass_scale * v,
                          mass_scale=mass_scale, length_scale=length_scale)


def physical_limits(model) -> PhysicalLimits:
    """``model``'s physical bounds: the dissertation's for the built-in models and any model not
    derived from a real quadruped; at dynamic similarity for a derived one (docs/robots.md).
    Computed once per model object."""
    cached = getattr(model, "_physical_limits", None)
    if cached is not None:
        return cached
    from .robots import REFERENCE_LEG_LENGTH, REFERENCE_MASS, derived_name, leg_length

    if derived_name(model) is None:
        out = _dissertation_limits()
    else:
        out = scaled_limits(model.total_mass / REFERENCE_MASS, leg_length(model) / REFERENCE_LEG_LENGTH)
    try:
        model._physical_limits = out
    except AttributeError:  # pragma: no cover - a model type without a writable dict
        pass
    return out


@quick_init
@dataclass(frozen=True)
class Constraint:
    """One feasibility constraint.

    Attributes
    ----------
    name : str
        As reported in :class:`pinospine.Violation` and the JSON ``violations``.
    side : {"lower", "upper", "range"}
        ``value >= bound`` (lower), ``value <= bound`` (upper), or inside a range of
        :data:`JOINT_RANGES` (range; reported against the limit passed).
    bound : float or None
        The bound (in ``unit``) of the dissertation's model; None when the evaluation's options
        set it. A size-dependent bound (:class:`PhysicalLimits`) is passed by the check.
    scale : float or None
        The natural scale (same unit) the excess is divided by in the violation measure; None:
        the bound the check was made against (the size-dependent bounds, so that a scaled
        robot's margins are measured relative to its own bound).
    where : str
        Where in the stride it is checked (phase / transition labels).
    source : str
        Dissertation section, or ``closure`` / ``added`` for what the formulation adds.
    unit : str
    description : str
        What is measured, as the documentation states it.
    tolerance : float
        The check allows ``bound -/+ tolerance`` (numerical zero); the reported bound is ``bound``.
    """

    name: str
    side: str
    bound: float | None
    scale: float | None
    where: str
    source: str
    unit: str
    description: str
    tolerance: float = 0.0

    def violated(self, value: float, bound: float | None = None) -> bool:
        """True when ``value`` is past the bound (beyond the tolerance) or not a number (one-sided
        constraints; a range is checked by :func:`joint_range_violations`)."""
        if self.side == "range":
            raise ValueError(f"{self.name} is a range: check it with joint_range_violations")
        b = self.bound if bound is None else bound
        if self.side == "lower":
            return not value >= b - self.tolerance
        return not value <= b + self.tolerance

    def excess(self, value: float, bound: float) -> float:
        """How far past ``bound`` the ``value`` is, in units of :attr:`scale` (30 when not finite).
        A ``range`` constraint is reported against the limit it passes: the distance to it."""
        if self.side == "range":
            d = abs(value - bound)
        else:
            d = (bound - value) if self.side == "lower" else (value - bound)
        return max(d, 0.0) / self.scale_at(bound) if math.isfinite(d) else 30.0

    def scale_at(self, bound: float) -> float:
        """The natural scale of a check against ``bound``: :attr:`scale`, or ``|bound|`` when the
        scale is relative (None)."""
        return self.scale if self.scale is not None else abs(bound)


def _rows() -> tuple[Constraint, ...]:
    c = Constraint
    return (
        c("duration", "lower", MIN_DURATION, 0.05, "phase", "closure", "s", "every phase lasts at least 1 ms"),
        c("stance_duration", "lower", None, 0.005, "2, 4", "added", "s",
          "each stance lasts at least min_stance, only when min_stance is given (the 1 ms of duration is a "
          "numerical floor)"),
        c("duration_limit", "upper", MAX_DURATION, 0.05, "phase", "closure", "s",
          "no phase lasts more than 2 s (the grid's longest stride lasts 1.1 s); not integrated when longer"),
        c("apex_height", "lower", 0.0, 0.05, "1a", "closure", "m",
          "apex above the centre of mass at rear lift-off (strictly)"),
        c("fixed_point", "upper", FIXED_POINT_TOLERANCE, 1.0, "phase", "§3.2.1", "m, rad",
          "the phase's fixed point converged (end-configuration residual); measured on a log scale"),
        c("stance_force_compressive", "lower", 0.0, 100.0, "2, 4", "§3.1.7.2", "N",
          "vertical ground force Fz >= 0 throughout the stance"),
        c("stance_friction", "upper", FRICTION, FRICTION, "2, 4", "§3.1.7.2", "",
          "|Fx| / Fz <= 0.65 throughout the stance (where compressive)"),
        c("impulse_compressive", "lower", 0.0, 10.0, "1b2, 23, 34, 41a", "§3.1.7.2", "N*s",
          "vertical foot impulse >= 0"),
        c("impulse_friction", "upper", FRICTION, FRICTION, "1b2, 23, 34, 41a", "§3.1.7.2", "",
          "|I_x| / I_z <= 0.65 (compressive impulses)"),
        c("ankle_impulse", "upper", ANKLE_IMPULSE_LIMIT, None, "1b2, 23, 34, 41a", "§3.1.7.3",
          "N*m*s", "|I_ankle| <= 2 N*m*s (a derived robot: at dynamic similarity, PhysicalLimits)"),
        c("impulse_magnitude", "upper", None, IMPULSE_LIMIT, "1b2, 23, 34, 41a", "§3.1.8.1", "N*s",
          "|I_F| <= force_limit, only when force_limit is given (always reported in the metrics)"),
        c("touchdown_foot_velocity", "upper", TOUCHDOWN_FOOT_SPEED, None, "1b2", "§3.2.3", "m/s",
          "|vx| of the front foot before touchdown <= 0.5 m/s (a derived robot: at dynamic similarity, "
          "PhysicalLimits; the 10 % rule of §3.1.7.4 is reported as the metric touchdown_ten_percent_rule)"),
        c("midflight_closure", "upper", CLOSURE_TOLERANCE, CLOSURE_TOLERANCE, "1a1b", "§3.2.4", "",
          "|dL| / (m v a) <= 1e-4: angular momentum about the centre of mass equal across mid-flight"),
        c("swing_foot_clearance", "lower", 0.0, 0.05, "phase:foot", "added", "m",
          "every non-stance foot at z >= 0 (the touching-down foot only before its touchdown instant, the "
          "foot that just lifted off only after its lift-off)",
          GROUND_TOLERANCE),
        c("touchdown_direction", "upper", 0.0, 0.5, "1b2, 34", "added", "m/s",
          "the touching-down foot moves downward (vz <= 0)", FOOT_DIRECTION_TOLERANCE),
        c("liftoff_direction", "lower", 0.0, 0.5, "23, 41a", "added", "m/s",
          "the lifting foot leaves upward (vz >= 0 after the impulse)", FOOT_DIRECTION_TOLERANCE),
        c("forward_travel", "lower", 0.0, 1.0, "phase", "added", "m/s",
          "every phase's mean forward centre-of-mass speed is >= 0 (free timing; the mean-speed rule implies it)"),
        c("joint_range", "range", None, math.radians(10.0), "phase:quantity", "added", "rad",
          "every trajectory sample inside the anatomical range of each quantity of JOINT_RANGES "
          "(with joint_limits=True); the value is the sample furthest outside, the bound the limit it passes"),
    )


@quick_init
@dataclass(frozen=True)
class JointRange:
    """The anatomical range of one angle (thesis coordinates, degrees; docs/formulation.md,
    "Joint ranges").

    ``quantity``: ``pitch`` (each torso segment's angle from the horizontal, nose up positive),
    ``spine`` (theta2 - theta1, positive = the spine sags / extends), ``hip_rear`` (alpha2),
    ``hip_front`` (alpha3), ``knee_rear`` (alpha1 - alpha2; negative = the knee points forward,
    as a stifle does), ``knee_front`` (alpha4 - alpha3; positive = the knee points back, as an
    elbow does).
    """

    quantity: str
    low: float
    high: float
    reason: str


# Defaults (degrees). The virtual leg lumps several segments, so the ranges are generous
# envelopes of the animal's, chosen from anatomy, not from what any gait needs:
# - knees: the direction of each leg's middle joint is what a dog's (and Hildebrand's cheetah's)
#   legs have, stifle forward and elbow back; 0 (straight) is allowed; full flexion from
#   goniometry of Labrador retrievers (Jaegger, Marcellin-Little & Levine 2002, Am. J. Vet. Res.
#   63: stifle flexion to ~42 deg, elbow to ~36 deg joint angle, i.e. ~138 / ~144 deg of bend).
# - hips: the same study's hip range (~50-162 deg between pelvis and femur) with a pelvis
#   inclined ~30 deg to the spine puts the femur between ~-42 and ~+70 deg of the torso's
#   downward perpendicular; widened to -60..+75 for the lumped virtual leg. The fore leg's upper
#   segment lumps scapula and humerus (the scapula swings with the stride), so it gets the
#   symmetric -75..+75.
# - torso: each segment within +-30 deg of the horizontal (galloping dogs and cheetahs pitch
#   their trunk by ~10-20 deg); spine bend within +-40 deg (the sagittal spine range a galloping
#   cheetah or greyhound uses, ~30-60 deg in all, centred).
JOINT_RANGES: tuple[JointRange, ...] = (
    JointRange("pitch", -30.0, 30.0, "trunk pitch of galloping quadrupeds, generous"),
    JointRange("spine", -40.0, 40.0, "sagittal spine bend of galloping cheetahs / greyhounds, generous"),
    JointRange("hip_rear", -60.0, 75.0, "canine hip range (Jaegger et al. 2002), pelvis at ~30 deg"),
    JointRange("hip_front", -75.0, 75.0, "shoulder + scapula (lumped), symmetric envelope"),
    JointRange("knee_rear", -140.0, 0.0, "stifle points forward; flexion limit ~138 deg"),
    JointRange("knee_front", 0.0, 145.0, "elbow points back; flexion limit ~144 deg"),
)


CONSTRAINTS: dict[str, Constraint] = {c.name: c for c in _rows()}


class Check(NamedTuple):
    """One constraint as evaluated at one place of a stride, satisfied or not: the value the
    check compared with ``bound`` on ``side`` ("lower": ``value >= bound``, "upper": ``value <=
    bound``; a joint range is two checks, one per limit). Every check of an evaluation is kept
    in :attr:`pinospine.GaitResult.constraint_values`; the local refinement
    (:mod:`pinospine.refinement`) reads their :func:`margin`."""

    name: str
    where: str
    side: str
    value: float
    bound: float


def margin(check: Check) -> float:
    """How far inside its bound a check is, in its constraint's natural scale (the violation
    measure's): >= 0 when satisfied within the constraint's tolerance, -30 when not finite."""
    row = CONSTRAINTS[check.name]
    v, b = check.value, check.bound
    d = (v - (b - row.tolerance)) if check.side == "lower" else ((b + row.tolerance) - v)
    return d / row.scale_at(b) if math.isfinite(d) else -30.0


def excess(name: str, value: float, bound: float) -> float:
    """The violation measure's term for constraint ``name``: its excess over ``bound`` in its
    natural scale. A fixed point that did not converge counts 10 plus the decades its residual
    lies above the tolerance (at most 30), so any stride whose phases all converge ranks first."""
    if name == "fixed_point":
        return 10.0 + min(math.log10(max(value, 1e-10) / FIXED_POINT_TOLERANCE), 20.0) if math.isfinite(value) else 30.0
    row = CONSTRAINTS.get(name)
    if row is None:  # a constraint this version does not know (a document from a newer one)
        d = value - bound
        return max(d, 0.0) if math.isfinite(d) else 30.0
    return row.excess(value, bound)


def markdown_table() -> str:
    """The constraint table of ``docs/formulation.md`` (generated from :data:`CONSTRAINTS`)."""
    lines = ["| name | side | bound | scale | where | source | what |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for c in CONSTRAINTS.values():
        bound = "option" if c.bound is None else f"{c.bound:g} {c.unit}".strip()
        if c.side == "range":
            bound = "JOINT_RANGES"
        side = {"lower": "≥", "upper": "≤", "range": "in"}[c.side]
        tol = f" (± {c.tolerance:g})" if c.tolerance else ""
        scale = "the bound" if c.scale is None else f"{c.scale:g}"
        lines.append(f"| `{c.name}` | {side} | {bound}{tol} | {scale} | {c.where} | {c.source} | "
                     f"{c.description.replace('|', chr(92) + '|')} |")
    return "\n".join(lines)


def joint_range_table() -> str:
    """The joint-range table of ``docs/formulation.md`` (generated from :data:`JOINT_RANGES`)."""
    lines = ["| quantity | low (deg) | high (deg) | reason |", "| --- | --- | --- | --- |"]
    lines += [f"| `{r.quantity}` | {r.low:g} | {r.high:g} | {r.reason} |" for r in JOINT_RANGES]
    return "\n".join(lines)


def joint_quantities(coordinates: tuple[str, ...], Q) -> dict[str, object]:
    """The angles of :data:`JOINT_RANGES` (rad) of thesis configurations ``Q`` (rows) of a
    model with these ``coordinates``: ``{"pitch:theta1": array, "spine": array, ...}``."""
    col = {c: i for i, c in enumerate(coordinates)}
    out = {}
    for t in ("theta", "theta1", "theta2"):
        if t in col:
            out[f"pitch:{t}"] = Q[:, col[t]]
    if "theta1" in col and "theta2" in col:
        out["spine"] = Q[:, col["theta2"]] - Q[:, col["theta1"]]
    out["hip_rear"] = Q[:, col["alpha2"]]
    out["hip_front"] = Q[:, col["alpha3"]]
    out["knee_rear"] = Q[:, col["alpha1"]] - Q[:, col["alpha2"]]
    out["knee_front"] = Q[:, col["alpha4"]] - Q[:, col["alpha3"]]
    return out


def joint_range_checks(coordinates: tuple[str, ...], label: str, Q) -> list[Check]:
    """Both limits of every quantity of :data:`JOINT_RANGES` over configurations ``Q`` (phase
    ``label``'s samples): the least value against the low limit, the largest against the high."""
    ranges = {r.quantity: (math.radians(r.low), math.radians(r.high)) for r in JOINT_RANGES}
    out = []
    for name, values in joint_quantities(coordinates, Q).items():
        lo, hi = ranges[name.split(":")[0]]
        out.append(Check("joint_range", f"{label}:{name}", "lower", float(values.min()), lo))
        out.append(Check("joint_range", f"{label}:{name}", "upper", float(values.max()), hi))
    return out


def joint_range_violations(coordinates: tuple[str, ...], label: str, Q, checks: list[Check] | None = None
                           ) -> list[tuple[str, float, float]]:
    """``(where, value, bound)`` of every quantity of configurations ``Q`` (phase ``label``'s
    samples) outside its range: the sample furthest outside, in rad, against the limit it passes.
    ``checks``: the :func:`joint_range_checks` of the same samples, when already made."""
    if checks is None:
        checks = joint_range_checks(coordinates, label, Q)
    out = []
    for low, high in zip(checks[0::2], checks[1::2], strict=True):
        vmin, lo, vmax, hi = low.value, low.bound, high.value, high.bound
        if not (math.isfinite(vmin) and math.isfinite(vmax)):
            out.append((low.where, math.nan, hi))
        elif lo - vmin >= vmax - hi and vmin < lo:
            out.append((low.where, vmin, lo))
        elif vmax > hi:
            out.append((low.where, vmax, hi))
    return out


__all__ = ["ANKLE_IMPULSE_LIMIT", "CLOSURE_TOLERANCE", "CONSTRAINTS", "Check", "Constraint", "FRICTION",
           "IMPULSE_LIMIT", "JOINT_RANGES", "JointRange", "MIN_DURATION", "PhysicalLimits", "TOUCHDOWN_FOOT_SPEED",
           "excess", "physical_limits", "scaled_limits",
           "joint_quantities",
           "joint_range_checks", "joint_range_table", "joint_range_violations", "margin", "markdown_table"]
