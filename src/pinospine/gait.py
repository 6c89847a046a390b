"""One cyclic bounding stride from a decision vector: five phases, five impulsive
transitions, constraints, energetics and cost of transport (docs/formulation.md).

Cycle (CONVENTIONS §3): ``1b`` descending extended flight -> ``1b2`` front touchdown -> ``2``
front stance -> ``23`` front lift-off -> ``3`` gathered flight -> ``34`` rear touchdown -> ``4``
rear stance -> ``41a`` rear lift-off -> ``1a`` ascending extended flight -> ``1a1b`` mid-flight.

Closure (formulation notes, adopted): the centre of mass is at the apex ``(0, h)`` with zero
vertical velocity at the start of 1b and at ``(SL, h)`` at the end of 1a; every phase lasts the
time its centre of mass needs to advance at the mean speed, so the durations add up to
exactly ``1/SF``; 1b fixes ``h``, 1a fixes the rear foot plant. The angular momentum about
the centre of mass must agree on both sides of 1a1b (joint impulses cannot change it): with
``closure="solve"`` (default) the whole-body pitch at the apex is solved so that it does (the
decision vector's apex pitch is the starting guess, the solved value is reported), with
``closure="constraint"`` the mismatch is a constraint (0.01 %, §3.2.4).
"""

from __future__ import annotations

import json
import math
import weakref
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from . import _checks
from ._records import quick_init
from .decision import DEFAULT_TORQUES, TORQUE_LIMIT, WAYPOINTS, split_decision
from .errors import PinospineError
from .fixed_points import (
    TOLERANCE,
    FixedPoint,
    FixedPointTable,
    _solve,
    default_table,
    end_state_error,
    refresh_jacobian,
)
from .models import GRAVITY, QuadrupedModel, TransitionImpulses, load_model
from .phases import MAX_STEP, Trajectory, engine, n_steps_for, simulate_phase, trajectory_on_grid

SCHEMA = "pinospine.gait/1"
PHASE_LABELS = ("1b", "2", "3", "4", "1a")
TRANSITION_LABELS = ("1b2", "23", "34", "41a", "1a1b")
PHASE_KIND = {"1b": "flight", "2": "front_stance", "3": "flight", "4": "rear_stance", "1a": "flight"}
TRANSITION_FOOT = {"1b2": "front", "23": "front", "34": "rear", "41a": "rear", "1a1b": None}

# Bounds (dissertation §3.1.7-3.2.4)
FRICTION = 0.65
ANKLE_IMPULSE_LIMIT = 2.0  # N*m*s
FORCE_IMPULSE_LIMIT = 50.0  # N*s, reported; enforced only with force_limit
TOUCHDOWN_FOOT_SPEED = 0.5  # m/s, front foot horizontal velocity at 1b2
CLOSURE_TOLERANCE = 1e-4  # 0.01 % of the momentum scale m * v * a
MIN_DURATION = 1e-3  # s
# largest integration error accepted on a phase's end state (m, rad); a velocity error counts as
# the position error it makes over the phase's duration, |dqd| * T (as in the
# integration_error_estimate metric): 1e-9 m/s over a 0.05 s phase is 5e-11 m
ACCURACY = 1e-9
MAX_REFINEMENTS = 4
# The largest RK step a gait's phases start at (s), twice simulate_phase's defaults: every
# phase's end state is checked to ACCURACY and its step halved when needed. Measured, most
# gathered flights meet it at 40 ms (their tucked legs are slow, ~7 rad/s) while the extended
# flights, whose legs whip at 20-70 rad/s, are refined to 5-10 ms either way; stances started at
# 5 ms instead of 2.5 ms made a replayed quick search 5-9 % faster with the same complete and
# feasible gaits and minimum CoT to 2e-11 (at 7.5-10 ms: one gait fewer complete, CoT moved 5e-10).
GAIT_FLIGHT_STEP = 0.04
GAIT_STANCE_STEP = 0.005
GROUND_TOLERANCE = 1e-6  # m
JACOBIAN_FRESH = 1e-3  # m, rad: a flight Jacobian taken where the residual was larger is refreshed for the closure


@quick_init
@dataclass(frozen=True)
class Violation:
    """A constraint a gait does not meet: ``value`` against ``bound`` at ``where``."""

    name: str
    where: str
    value: float
    bound: float

    def to_dict(self) -> dict:
        return {"name": self.name, "where": self.where, "value": _num(self.value), "bound": _num(self.bound)}


@quick_init
@dataclass(frozen=True, eq=False)
class PhaseResult:
    """One phase of the stride (thesis coordinates)."""

    label: str
    kind: str
    duration: float
    torques: dict[str, float]
    q0: np.ndarray
    qd0: np.ndarray
    q1: np.ndarray
    qd1: np.ndarray
    fixed_point: FixedPoint | None = None
    trajectory: Trajectory | None = None


class _EnergyChangeByBody(Mapping):
    """``{body: (translational, rotational)}`` kinetic-energy change (J) of one jump at thesis
    configuration ``q`` from velocity ``qd_b`` to ``qd_a``, computed on first access (a search
    reads only the total, ``kinetic_energy_change``; the two parts of every body sum to it to
    rounding)."""

    def __init__(self, model: QuadrupedModel, q: np.ndarray, qd_b: np.ndarray, qd_a: np.ndarray):
        self._model, self._state, self._value = model, (q, qd_b, qd_a), None

    def _get(self) -> dict[str, tuple[float, float]]:
        if self._value is None:
            m = self._model
            q, qd_b, qd_a = (m._P @ x for x in self._state)
            b = m._energy_by_body(q, qd_b)
            a = m._energy_by_body(q, qd_a)
            self._value = {k: (a[k][0] - b[k][0], a[k][1] - b[k][1]) for k in b}
            self._model = self._state = None
        return self._value

    def __getitem__(self, key):
        return self._get()[key]

    def __iter__(self):
        return iter(self._get())

    def __len__(self) -> int:
        return len(self._get())

    def __repr__(self) -> str:
        return repr(self._get())

    def __getstate__(self) -> dict:  # pickles as its values (not the model)
        return {"_value": self._get(), "_model": None, "_state": None}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)


@quick_init
@dataclass(frozen=True, eq=False)
class TransitionResult:
    """One impulsive transition.

    ``energy_by_body`` is ``{body: (translational, rotational)}``, the kinetic-energy change (J)
    of each body across the jump (a mapping computed on first access); its parts sum to
    ``kinetic_energy_change``.
    """

    label: str
    foot: str | None
    q: np.ndarray
    qd_before: np.ndarray
    qd_after: np.ndarray
    impulses: TransitionImpulses
    kinetic_energy_change: float
    energy_by_body: Mapping[str, tuple[float, float]]
    work_by_joint: dict[str, float]


@quick_init
@dataclass(frozen=True, eq=False)
class GaitResult:
    """A complete (or, with reasons, incomplete) stride and everything measured on it.

    ``feasible`` is True only for a complete stride with no violation. ``phases`` and
    ``transitions`` are dicts keyed by their labels, in cycle order.
    """

    model: str
    kind: str
    coordinates: tuple[str, ...]
    joints: tuple[str, ...]
    speed: float
    stride_frequency: float
    decision: np.ndarray
    active_torques: dict[str, float]
    complete: bool
    violations: list[Violation]
    phases: dict[str, PhaseResult]
    transitions: dict[str, TransitionResult]
    total_work: float
    cost_of_transport: float
    selection_objective: float
    metrics: dict = field(default_factory=dict)

    @property
    def stride_length(self) -> float:
        return self.speed / self.stride_frequency

    @property
    def feasible(self) -> bool:
        return self.complete and not self.violations

    @property
    def violation_measure(self) -> float:
        """Sum of the normalised constraint excesses (0 when feasible); ranks infeasible gaits."""
        return float(sum(_excess(v) for v in self.violations))

    def energy_profile(self) -> dict[str, np.ndarray]:
        """Kinetic, potential and total energy (J) through the stride on the trajectory samples:
        ``{"t": s from the apex, "kinetic", "potential", "total", "phase": label per sample}``."""
        m = load_model(self.model) if self.model in ("rigid", "articulated") else None
        if m is None or not self.complete:
            raise PinospineError("energy_profile needs a complete stride of a built-in model")
        t, ke, pe, lab = [], [], [], []
        t0 = 0.0
        for label, p in self.phases.items():
            tr = p.trajectory
            t.append(t0 + tr.t)
            ke.append([m.kinetic_energy(q, qd) for q, qd in zip(tr.q, tr.qd, strict=True)])
            pe.append([m.potential_energy(q) for q in tr.q])
            lab += [label] * len(tr.t)
            t0 += p.duration
        ke_a, pe_a = np.concatenate(ke), np.concatenate(pe)
        return {"t": np.concatenate(t), "kinetic": ke_a, "potential": pe_a, "total": ke_a + pe_a,
                "phase": np.array(lab)}

    def to_dict(self, trajectories: bool = True) -> dict:
        """The JSON document of CONVENTIONS §4 (plus ``metrics`` and, optionally, trajectories)."""
        phases = []
        for label in PHASE_LABELS:
            p = self.phases.get(label)
            if p is None:
                continue
            item = {"label": label, "kind": p.kind, "duration": p.duration, "torques": dict(p.torques),
                    "q0": _list(p.q0), "qd0": _list(p.qd0), "q1": _list(p.q1), "qd1": _list(p.qd1)}
            if p.fixed_point is not None:
                item["fixed_point"] = {"converged": p.fixed_point.converged, "residual": _num(p.fixed_point.residual),
                                       "iterations": p.fixed_point.iterations, "source": p.fixed_point.source,
                                       "reason": p.fixed_point.reason}
            if trajectories and p.trajectory is not None:
                tr = p.trajectory
                item["trajectory"] = {"t": _list(tr.t), "q": tr.q.tolist(), "qd": tr.qd.tolist(),
                                      "ground_force": None if tr.ground_force is None else tr.ground_force.tolist()}
            phases.append(item)
        transitions = []
        for label in TRANSITION_LABELS:
            t = self.transitions.get(label)
            if t is None:
                continue
            imp = t.impulses
            transitions.append({
                "label": label, "foot": t.foot, "q": _list(t.q), "qd_before": _list(t.qd_before),
                "qd_after": _list(t.qd_after),
                "impulses": {"joints": dict(imp.joints), "force": None if imp.force is None else _list(imp.force),
                             "ankle": imp.ankle},
                "kinetic_energy_change": t.kinetic_energy_change,
                "energy_by_body": {b: {"translational": e[0], "rotational": e[1]} for b, e in t.energy_by_body.items()},
                "work_by_joint": dict(t.work_by_joint),
            })
        return {
            "schema": SCHEMA, "model": self.model, "kind": self.kind, "coordinates": list(self.coordinates),
            "joints": list(self.joints), "speed": self.speed, "stride_frequency": self.stride_frequency,
            "stride_length": self.stride_length, "decision": _list(self.decision),
            "active_torques": dict(self.active_torques), "feasible": self.feasible, "complete": self.complete,
            "violations": [v.to_dict() for v in self.violations], "phases": phases, "transitions": transitions,
            "total_work": _num(self.total_work), "cost_of_transport": _num(self.cost_of_transport),
            "selection_objective": _num(self.selection_objective), "metrics": _jsonable(self.metrics),
        }

    def to_json(self, path: str | Path | None = None, trajectories: bool = True) -> str:
        """Serialise (CONVENTIONS §4); write to ``path`` when given. Returns the JSON text."""
        text = json.dumps(self.to_dict(trajectories), indent=1, allow_nan=True)
        if path is not None:
            p = Path(path)
            tmp = p.with_name(p.name + ".tmp")
            tmp.write_text(text)
            tmp.replace(p)
        return text


# ------------------------------------------------------------------------------ helpers
def _num(x):
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else (None if math.isnan(x) else x)


def _list(a) -> list[float]:
    return [float(v) for v in np.asarray(a).ravel()]


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.floating | float):
        return _num(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


_SCALE = {"duration": 0.05, "apex_height": 0.05, "fixed_point": 1.0, "stance_force_compressive": 100.0,
          "stance_friction": 0.65, "impulse_compressive": 10.0, "impulse_friction": 0.65, "ankle_impulse": 2.0,
          "impulse_magnitude": 50.0, "touchdown_foot_velocity": 0.5, "midflight_closure": CLOSURE_TOLERANCE,
          "swing_foot_clearance": 0.05, "liftoff_direction": 0.5, "touchdown_direction": 0.5}


def _excess(v: Violation) -> float:
    """How far past its bound a violation is, in units of the constraint's natural scale."""
    if v.name == "fixed_point":
        return 10.0 + min(math.log10(max(v.value, 1e-10) / TOLERANCE), 20.0) if math.isfinite(v.value) else 30.0
    scale = _SCALE.get(v.name, 1.0)
    lower_bounded = v.name in ("duration", "apex_height", "stance_force_compressive", "impulse_compressive",
                               "swing_foot_clearance", "liftoff_direction")
    d = (v.bound - v.value) if lower_bounded else (v.value - v.bound)
    return max(d, 0.0) / scale if math.isfinite(d) else 30.0


# ------------------------------------------------------------------------------ geometry
@dataclass
class _Stride:
    """Waypoint configurations and durations of a stride (before any dynamics)."""

    configs: dict[str, np.ndarray]
    durations: dict[str, float]
    apex_height: float
    foot_front: float
    foot_rear: float
    violations: list[Violation]
    footholds: dict[str, np.ndarray] = field(default_factory=dict)  # stance label -> foot point [x, 0] (m)


def _offsets(model: QuadrupedModel, angles: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Centre of mass and both feet ``[x, z]`` (m) of the body at ``angles`` with its base point
    at the origin."""
    q = np.concatenate([[0.0, 0.0], angles])
    return model._com_and_feet(q)


def _offsets_of(model: QuadrupedModel, angle_sets) -> list[tuple[np.ndarray, dict[str, np.ndarray]]]:
    """:func:`_offsets` of several angle sets from one kernel call (``kernel.com_and_points``)."""
    eng = engine(model)
    Q = np.zeros((len(angle_sets), model.n))
    Q[:, 2:] = angle_sets
    C, P = eng.kernel.com_and_points("flight", Q @ model._P.T, eng.sample_points["flight"])
    return [(C[i, 0:3:2], {"rear": P[i, 0:3:2], "front": P[i, 3:6:2]}) for i in range(len(Q))]


def stride_geometry(model: QuadrupedModel, speed: float, stride_frequency: float,
                    angles: dict[str, np.ndarray], foot_front: float) -> _Stride:
    """Place the five waypoints and time the five phases (formulation, docs/formulation.md)."""
    v, sl = speed, speed / stride_frequency
    g = GRAVITY
    viol: list[Violation] = []
    # (x, z) of each waypoint's centre of mass and feet relative to its base point, as floats
    # (the arithmetic below is on scalars: a few dozen 2-vector numpy operations cost more)
    c, f = {}, {}
    for w, (cw, fw) in zip(WAYPOINTS, _offsets_of(model, [angles[w] for w in WAYPOINTS]), strict=True):
        c[w] = cw.tolist()
        f[w] = {"rear": fw["rear"].tolist(), "front": fw["front"].tolist()}
    base2 = (foot_front - f["2"]["front"][0], 0.0 - f["2"]["front"][1])  # 0.0 - z: no signed zeros
    base3 = (foot_front - f["3"]["front"][0], 0.0 - f["3"]["front"][1])
    com2 = (base2[0] + c["2"][0], base2[1] + c["2"][1])
    com3_x = base3[0] + c["3"][0]
    t1b = com2[0] / v
    h = com2[1] + 0.5 * g * max(t1b, 0.0) ** 2
    base1b = (0.0 - c["1b"][0], h - c["1b"][1])
    z1a = c["1a"][1] - f["1a"]["rear"][1]  # centre-of-mass height at rear lift-off
    rise = h - z1a
    if rise <= 0.0:
        viol.append(Violation("apex_height", "1a", float(rise), 0.0))
        t1a = 0.0
    else:
        t1a = math.sqrt(2.0 * rise / g)
    com1a_x = sl - v * t1a
    foot_rear = com1a_x - (c["1a"][0] - f["1a"]["rear"][0])
    base1a = (foot_rear - f["1a"]["rear"][0], 0.0 - f["1a"]["rear"][1])
    base4 = (foot_rear - f["4"]["rear"][0], 0.0 - f["4"]["rear"][1])
    com4_x = base4[0] + c["4"][0]
    durations = {"1b": t1b, "2": (com3_x - com2[0]) / v, "3": (com4_x - com3_x) / v,
                 "4": (com1a_x - com4_x) / v, "1a": t1a}
    for label, t in durations.items():
        if not t >= MIN_DURATION:
            viol.append(Violation("duration", label, float(t), MIN_DURATION))
    configs = {w: np.concatenate([b, angles[w]]) for w, b in
               (("1b", base1b), ("2", base2), ("3", base3), ("4", base4), ("1a", base1a))}
    return _Stride(configs, durations, float(h), float(foot_front), float(foot_rear), viol,
                   {"2": np.array([foot_front, 0.0]), "4": np.array([foot_rear, 0.0])})


def _rotate_apex(model: QuadrupedModel, angles_1b: np.ndarray, delta: float) -> np.ndarray:
    """Apex angles with the whole body pitched by ``delta`` (torso angles; legs are relative)."""
    a = angles_1b.copy()
    a[: 1 if model.kind == "rigid" else 2] += delta
    return a


_ROTATION = np.array([[0.0, -1.0], [1.0, 0.0]])  # d/d(eps) of a counter-clockwise rotation by eps of (x, z)


def _rotation_generator(model: QuadrupedModel, q: np.ndarray) -> np.ndarray:
    """``d/d eps`` of configuration ``q`` pitched as a whole by ``eps`` about its centre of mass
    (thesis coordinates: the base point turns about the centre of mass, the torso angles grow
    by eps, the relative leg angles stay)."""
    r = np.zeros(model.n)
    r[:2] = _ROTATION @ (q[:2] - model._com_and_feet(q)[0])
    r[2: 3 if model.kind == "rigid" else 4] = 1.0
    return r


def _rotation_velocity(model: QuadrupedModel, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """``d/d eps`` of velocity ``qd`` carried along by that pitch (the base velocity relative to
    the centre of mass's turns with the body)."""
    w = np.zeros(model.n)
    w[:2] = _ROTATION @ (qd[:2] - model._momentum(q, qd)[:2] / model.total_mass)
    return w


def _closure_tangents(model: QuadrupedModel, q_apex: np.ndarray, q_touchdown: np.ndarray, q_liftoff: np.ndarray,
                      f1b: FixedPoint, f1a: FixedPoint):
    """Derivatives with respect to the apex pitch delta of the mid-flight closure and of the two
    extended flights' fixed points: ``(dDL/d delta, dqd0_1b/d delta, dqd0_1a/d delta)``, or None
    without both Jacobians.

    1a ends at the pitched apex: ``J1a dqd0_1a = rho(q_apex)`` (rho: the pitch generator). 1b
    starts there. A flight has no external torque about its centre of mass and no internal
    force that depends on orientation, so pitching a solution as a whole gives a solution; with
    ``Phi`` the flight map this reads ``Phi_q rho(q0) + J w = rho(q1)`` (w: how the pitch carries
    the velocity), whence ``dqd0_1b = w - J1b^-1 rho(q_touchdown)``. The angular momentum about
    the centre of mass is invariant under the same pitch, so
    ``dL_1b = -A J1b^-1 rho(q_touchdown)`` and ``dL_1a = A J1a^-1 rho(q_apex)``, with ``A x`` the
    angular momentum of velocity ``x`` (linear in it). Checked against finite differences of
    re-solved flights in tests/test_closure.py.
    """
    if f1b.jacobian is None or f1a.jacobian is None:
        return None
    try:
        a = np.linalg.solve(f1b.jacobian, _rotation_generator(model, q_touchdown))
        b = np.linalg.solve(f1a.jacobian, _rotation_generator(model, q_apex))
    except np.linalg.LinAlgError:
        return None
    slope = -float(model._momentum(q_apex, a)[2]) - float(model._momentum(q_liftoff, b)[2])
    return slope, _rotation_velocity(model, q_apex, f1b.qd0) - a, b


def _closure_features(model: QuadrupedModel, x: np.ndarray, speed: float, sf: float, torques: dict) -> np.ndarray:
    """What the solved apex pitch depends on: the decision without its whole-body apex pitch
    (the articulated model keeps the apex spine angle), the speed, SF and the torques."""
    k = model.n - 2
    apex = x[1:k] if model.kind == "rigid" else np.concatenate([[x[1] - x[0]], x[2:k]])
    return np.concatenate([apex, x[k: 5 * k + 1], [speed, sf, 1e-3 * torques["hip_rear"],
                                                   1e-3 * torques["hip_front"]]])


# ------------------------------------------------------------------------------ evaluate
def evaluate_gait(model, speed: float, stride_frequency: float, x, active_torques=None, *,
                  closure: str = "solve", table: FixedPointTable | None | bool = None,
                  samples_per_step: int = 2, force_limit: float | None = None) -> GaitResult:
    """Evaluate one stride of the bound from a decision vector.

    Parameters
    ----------
    model : QuadrupedModel or str
    speed : float
        Mean forward speed v (m/s).
    stride_frequency : float
        SF (1/s); the stride length is ``v / SF`` and the period ``1 / SF``.
    x : array_like
        Decision vector (:func:`pinospine.decision_names`): 26 (rigid) or 31 (articulated)
        values, or 2 more with the stance torques.
    active_torques : dict, optional
        ``{"hip_rear": G4, "hip_front": G2}`` constant stance torques (N*m, |G| <= 60); default
        -60 and -45 N*m (§3.1.9, propulsive). Ignored when ``x`` carries the torques.
    closure : {"solve", "constraint"}
        How the mid-flight angular momentum is closed (module docstring).
    table : FixedPointTable, None or False
        Fixed-point warm starts (None: the process-wide persistent table).
    samples_per_step : int
        Density of the trajectories on which path constraints are checked.
    force_limit : float, optional
        Enforce the impulse magnitude bound (N*s, §3.1.8.1); by default only reported.

    Returns
    -------
    GaitResult
        Infeasible gaits come back with their violations; only malformed input raises.
    """
    m = load_model(model)
    speed = _checks.positive("speed", speed)
    sf = _checks.positive("stride_frequency", stride_frequency)
    closure = _checks.choice("closure", closure, ("solve", "constraint"))
    angles, foot_front, x_torques = split_decision(m, x)
    torques = dict(DEFAULT_TORQUES)
    if x_torques is not None:
        torques = x_torques
    elif active_torques is not None:
        torques.update(_checks.torques("active_torques", active_torques, ("hip_rear", "hip_front")))
    for j, gval in torques.items():
        if abs(gval) > TORQUE_LIMIT + 1e-12:
            raise PinospineError(f"active torque {j} = {gval} N*m is outside the +-{TORQUE_LIMIT:g} N*m bound")
    if force_limit is not None:
        force_limit = _checks.positive("force_limit", force_limit)
    decision = np.asarray(x, dtype=float).copy()
    if table is None:
        table = default_table()
    geo = stride_geometry(m, speed, sf, angles, foot_front)
    common = dict(model=m.name, kind=m.kind, coordinates=m.coordinates, joints=m.joints, speed=speed,
                  stride_frequency=sf, active_torques=torques)
    metrics = {"durations": geo.durations, "apex_height": geo.apex_height, "foot_front": geo.foot_front,
               "foot_rear": geo.foot_rear}
    if geo.violations:
        return GaitResult(decision=decision, complete=False, violations=geo.violations, phases={}, transitions={},
                          total_work=math.nan, cost_of_transport=math.nan, selection_objective=math.nan,
                          metrics=metrics, **common)
    sl = speed / sf
    cfg = geo.configs
    stance_torque = {"2": {"hip_front": torques["hip_front"]}, "4": {"hip_rear": torques["hip_rear"]}}
    fps: dict[str, FixedPoint] = {}
    viol: list[Violation] = []

    # largest RK step per phase (None: the phase kind's default)
    steps: dict[str, float | None] = {lab: (GAIT_FLIGHT_STEP if PHASE_KIND[lab] == "flight" else GAIT_STANCE_STEP)
                                      for lab in PHASE_LABELS}
    accepted: set[str] = set()  # phases whose end state passed the accuracy check
    # Memory of the nearest stride evaluated with this table: its solved apex pitch (the
    # closure's start) and, for the same stride re-evaluated, each phase's step, which the
    # phase then starts at, so that refinements are not re-discovered at every evaluation (the
    # accuracy check still decides). Steps of merely neighbouring strides are not taken, nor
    # coarsened from the error estimates: measured, the estimates do not follow h^8 closely
    # enough between 20 and 2.5 ms, and finer steps than needed then spread through a search.
    closure_key = hint = None
    if closure == "solve" and isinstance(table, FixedPointTable):
        closure_key = _closure_features(m, decision, speed, sf, torques)
        found = table.stride_hint(m.name, closure_key)
        if found is not None:
            hint = found[1]
            same_stride = found[0] < 1e-24
    if hint is not None and same_stride:
        for i, label in enumerate(PHASE_LABELS):
            h = float(hint[1 + i])
            steps[label] = None if h == MAX_STEP[PHASE_KIND[label]] else h

    # the solves' inputs are the stride's own (finite waypoints, checked torques, each stance's
    # ends on its foothold): the checked entry point's argument checks and foot-placement test
    # are skipped, the footholds come from the geometry
    solve_table = table if isinstance(table, FixedPointTable) else None

    def solve(label, q_start, q_end, guess=None):
        if guess is not None and not np.isfinite(guess).all():
            guess = None
        return _solve(m, PHASE_KIND[label], q_start, q_end, geo.durations[label], guess,
                      stance_torque.get(label) or {}, solve_table, max_step=steps[label],
                      ground=geo.footholds.get(label))

    memo = table.accuracy_checks if isinstance(table, FixedPointTable) else None

    def accurate(label, fp, q_start, q_end):
        """Halve the phase's step until the fixed point's end state changes by <= ACCURACY on a
        grid 1.5 times as fine (at most MAX_REFINEMENTS times); the step then stays for the phase."""
        for _ in range(MAX_REFINEMENTS + 1):
            if not fp.converged:
                return fp
            # the check is a deterministic function of the phase's start state, duration, torques
            # and step: a shared table memoises it (a re-evaluated gait is not re-checked)
            key = (m.name, PHASE_KIND[label], q_start.tobytes(), fp.qd0.tobytes(), geo.durations[label],
                   tuple(sorted((stance_torque.get(label) or {}).items())), steps[label])
            err = memo.get(key) if memo is not None else None
            if err is None:
                err = end_state_error(m, PHASE_KIND[label], q_start, fp.qd0, geo.durations[label],
                                      stance_torque.get(label), steps[label], reference=(fp.q1, fp.qd1),
                                      velocity_time=geo.durations[label])
                if memo is not None:
                    if len(memo) > 50000:
                        memo.clear()
                    memo[key] = err
            if err <= ACCURACY:
                accepted.add(label)
                return fp
            h = steps[label] or MAX_STEP[PHASE_KIND[label]]
            h_new = 0.5 * h
            if h_new < MAX_STEP[PHASE_KIND[label]] * 0.5 ** MAX_REFINEMENTS - 1e-15:
                return fp
            steps[label] = h_new
            fp = solve(label, q_start, q_end, fp.qd0)
        return fp

    # phases independent of the apex pitch
    for label, a, b in (("2", cfg["2"], cfg["3"]), ("3", cfg["3"], cfg["4"]), ("4", cfg["4"], cfg["1a"])):
        fps[label] = accurate(label, solve(label, a, b), a, b)
    # the extended flight, with the mid-flight closure
    shift = np.zeros(m.n)
    shift[0] = sl
    mom_scale = m.total_mass * speed * 0.3  # m * v * a (kg*m^2/s)

    def mismatch(q1b, f1b, f1a) -> float:
        """Angular momentum at the apex minus that at rear lift-off (NaN unless both converged)."""
        if not (f1b.converged and f1a.converged):
            return math.nan
        return float(m._momentum(q1b, f1b.qd0)[2] - m._momentum(cfg["1a"], f1a.qd0)[2])

    def extended(delta, guesses=(None, None)):
        a1b = _rotate_apex(m, angles["1b"], delta)
        q1b = np.concatenate([np.array([0.0, geo.apex_height]) - _offsets(m, a1b)[0], a1b])
        f1b = solve("1b", q1b, cfg["2"], guesses[0])
        f1a = solve("1a", cfg["1a"], q1b + shift, guesses[1])
        return q1b, f1b, f1a, mismatch(q1b, f1b, f1a)

    # The closure starts from the solved apex pitch of the nearest stride the table remembers
    # (the solved pitch is a smooth function of the rest of the decision; the decision's own
    # pitch is only a starting guess), else from the decision's.
    delta = 0.0
    if hint is not None and math.isfinite(hint[0]) and abs(hint[0] - angles["1b"][0]) < 1.0:
        delta = float(hint[0]) - float(angles["1b"][0])
    q1b, f1b, f1a, dl = extended(delta)
    if not math.isfinite(dl) and delta != 0.0:  # the remembered pitch did not work here: the decision's
        delta = 0.0
        q1b, f1b, f1a, dl = extended(delta)
    if math.isfinite(dl):  # fix the flights' steps before the closure iterates on them
        f1b = accurate("1b", f1b, q1b, cfg["2"])
        f1a = accurate("1a", f1a, cfg["1a"], q1b + shift)
        dl = mismatch(q1b, f1b, f1a)  # NaN when a refined re-solve failed: no closure on it
    if closure == "solve" and math.isfinite(dl) and abs(dl) > 1e-9 * max(mom_scale, 1.0):
        # Newton on the apex pitch. Its slope is exact, from the two flights' Jacobians and
        # the flights' invariance under a whole-body pitch about the centre of mass
        # (_closure_tangents), and so are the first-order predictions of both flights' fixed
        # points at the new pitch, which start their Newton solves one step from convergence.
        # (The rigid-body estimate -I (1/T1a + 1/T1b) and secants remain for a Jacobian that
        # cannot be had: a singular one.)
        d_prev = dl_prev = None
        for _ in range(10):
            # the slope is only as exact as the Jacobians: a missing one (the solve needed none)
            # or one taken far from the solution is computed at the solution first
            if f1b.jacobian is None or f1b.jacobian_residual > JACOBIAN_FRESH:
                f1b = refresh_jacobian(m, f1b, q1b, max_step=steps["1b"])
            if f1a.jacobian is None or f1a.jacobian_residual > JACOBIAN_FRESH:
                f1a = refresh_jacobian(m, f1a, cfg["1a"], max_step=steps["1a"])
            tangents = _closure_tangents(m, q1b, cfg["2"], cfg["1a"], f1b, f1a)
            if tangents is not None:
                slope, t1b, t1a = tangents
            else:
                t1b = t1a = None
                if d_prev is not None and dl != dl_prev:
                    slope = (dl - dl_prev) / (delta - d_prev)
                else:
                    pin.ccrba(m.pin_model, m.pin_data, m.cmap.to_pin(q1b), np.zeros(m.n))
                    slope = -m.pin_data.Ig.inertia[1, 1] * (1.0 / geo.durations["1a"] + 1.0 / geo.durations["1b"])
            if not (math.isfinite(slope) and slope != 0.0):
                break
            d_new = delta - dl / slope
            step = d_new - delta
            guesses = ((f1b.qd0 + step * t1b, f1a.qd0 + step * t1a) if t1b is not None
                       else (f1b.qd0, f1a.qd0))
            q_n, f1b_n, f1a_n, dl_n = extended(d_new, guesses)
            if not math.isfinite(dl_n):
                break
            d_prev, dl_prev = delta, dl
            q1b, f1b, f1a, dl, delta = q_n, f1b_n, f1a_n, dl_n, d_new
            if abs(dl) <= 1e-9 * max(mom_scale, 1.0):
                break
    fps["1b"], fps["1a"] = f1b, f1a
    if (closure_key is not None and math.isfinite(dl) and abs(dl) <= 1e-9 * max(mom_scale, 1.0)
            and len(accepted) == len(PHASE_LABELS)):
        table.add_stride_hint(m.name, closure_key, np.array(
            [float(q1b[2])] + [steps[lab] or MAX_STEP[PHASE_KIND[lab]] for lab in PHASE_LABELS]))
    cfg = dict(cfg)
    cfg["1b"] = q1b
    decision_out = decision.copy()
    decision_out[: 1 if m.kind == "rigid" else 2] = q1b[2: 3 if m.kind == "rigid" else 4]
    metrics["apex_pitch_correction"] = delta
    for label in PHASE_LABELS:
        if not fps[label].converged:
            viol.append(Violation("fixed_point", label, fps[label].residual, TOLERANCE))
    if viol:
        phases = {lab: PhaseResult(lab, PHASE_KIND[lab], geo.durations[lab], stance_torque.get(lab, {}),
                                   cfg[lab], fps[lab].qd0, fps[lab].q1, fps[lab].qd1, fps[lab])
                  for lab in PHASE_LABELS}
        metrics["fixed_point_reasons"] = {lab: fps[lab].reason for lab in PHASE_LABELS if not fps[lab].converged}
        return GaitResult(decision=decision_out, complete=False, violations=viol, phases=phases, transitions={},
                          total_work=math.nan, cost_of_transport=math.nan, selection_objective=math.nan,
                          metrics=metrics, **common)
    return _assemble(m, geo, cfg, fps, stance_torque, decision_out, common, metrics, sl, dl, mom_scale,
                     samples_per_step, force_limit, steps)


def _assemble(m, geo, cfg, fps, stance_torque, decision, common, metrics, sl, dl, mom_scale, samples_per_step,
              force_limit, steps) -> GaitResult:
    viol: list[Violation] = []
    shift = np.zeros(m.n)
    shift[0] = sl
    phases: dict[str, PhaseResult] = {}
    for label in PHASE_LABELS:
        fp = fps[label]
        kind = PHASE_KIND[label]
        grid = fp.grid_states
        if (samples_per_step == 1 and grid is not None
                and len(grid[0]) == n_steps_for(geo.durations[label], steps[label], kind) + 1):
            # the converged shot already holds the phase on its grid: no re-integration
            tr = trajectory_on_grid(m, kind, cfg[label], geo.durations[label], stance_torque.get(label),
                                    grid[0], grid[1], geo.footholds.get(label))
        else:
            tr = simulate_phase(m, kind, cfg[label], fp.qd0, geo.durations[label], stance_torque.get(label),
                                max_step=steps[label], samples_per_step=samples_per_step)
        phases[label] = PhaseResult(label, PHASE_KIND[label], geo.durations[label], stance_torque.get(label, {}),
                                    cfg[label], fp.qd0, tr.q[-1], tr.qd[-1], fp, tr)
    metrics["refined_max_step"] = {lab: h for lab, h in steps.items() if h is not None}
    # ------------------------------------------------ path constraints
    stance_min_force: dict[str, float] = {}  # per stance: the least vertical ground force (N)
    stance_friction: dict[str, float] = {}  # and the largest |Fx| / Fz where compressive
    for label, p in phases.items():
        tr = p.trajectory
        stance_foot = {"2": "front", "4": "rear"}.get(label)
        along = tr.feet if tr.feet is not None else m.feet_along(tr.q)
        heights = {f: along[f][:, 1] for f in ("rear", "front") if f != stance_foot}
        for f, z in heights.items():
            zz = z[1:-1] if label in ("1b", "3") and f == {"1b": "front", "3": "rear"}[label] else z
            zmin = float(zz.min()) if len(zz) else 0.0
            if zmin < -GROUND_TOLERANCE:
                viol.append(Violation("swing_foot_clearance", f"{label}:{f}", zmin, 0.0))
        if stance_foot:
            fx, fz = tr.ground_force[:, 0], tr.ground_force[:, 1]
            fz_min = stance_min_force[label] = float(fz.min())
            if fz_min < 0.0:
                viol.append(Violation("stance_force_compressive", label, fz_min, 0.0))
            ratio = stance_friction[label] = _friction_ratio(fx, fz)
            if ratio > FRICTION:
                viol.append(Violation("stance_friction", label, ratio, FRICTION))
    # ------------------------------------------------ transitions
    links = {"1b2": ("1b", "2", cfg["2"]), "23": ("2", "3", cfg["3"]), "34": ("3", "4", cfg["4"]),
             "41a": ("4", "1a", cfg["1a"]), "1a1b": ("1a", "1b", cfg["1b"] + shift)}
    transitions: dict[str, TransitionResult] = {}
    jumps = _stride_jumps(m, [(q, phases[before].qd1, phases[after].qd0, TRANSITION_FOOT[label])
                              for label, (before, after, q) in links.items()])
    for (label, (before, after, q)), (imp, dke, work, vf_b, vf_a) in zip(links.items(), jumps, strict=True):
        foot = TRANSITION_FOOT[label]
        qd_b, qd_a = phases[before].qd1, phases[after].qd0
        # a mid-flight jump's momentum residual is a reported metric and the closure's violation
        transitions[label] = TransitionResult(label, foot, q, qd_b, qd_a, imp, dke,
                                              _EnergyChangeByBody(m, q, qd_b, qd_a), work)
        if foot is not None:
            ix, iz = float(imp.force[0]), float(imp.force[1])
            if iz < 0.0:
                viol.append(Violation("impulse_compressive", label, iz, 0.0))
            if abs(ix) > FRICTION * max(iz, 0.0) and iz >= 0.0:
                viol.append(Violation("impulse_friction", label, abs(ix) / max(iz, 1e-12), FRICTION))
            if abs(imp.ankle) > ANKLE_IMPULSE_LIMIT:
                viol.append(Violation("ankle_impulse", label, abs(imp.ankle), ANKLE_IMPULSE_LIMIT))
            mag = math.hypot(ix, iz)
            if force_limit is not None and mag > force_limit:
                viol.append(Violation("impulse_magnitude", label, mag, force_limit))
            if label in ("1b2", "34") and vf_b[1] > 1e-9:
                viol.append(Violation("touchdown_direction", label, float(vf_b[1]), 0.0))
            if label in ("23", "41a") and vf_a[1] < -1e-9:
                viol.append(Violation("liftoff_direction", label, float(vf_a[1]), 0.0))
            if label == "1b2":
                vx_td = float(vf_b[0])
    if abs(vx_td) > TOUCHDOWN_FOOT_SPEED:
        viol.append(Violation("touchdown_foot_velocity", "1b2", abs(vx_td), TOUCHDOWN_FOOT_SPEED))
    closure_rel = abs(dl) / mom_scale
    if not closure_rel <= CLOSURE_TOLERANCE:
        viol.append(Violation("midflight_closure", "1a1b", closure_rel, CLOSURE_TOLERANCE))
    # ------------------------------------------------ energetics (eqs. 3.11-3.12)
    stance_dke = {lab: m._kinetic_energy(phases[lab].q1, phases[lab].qd1) - m._kinetic_energy(phases[lab].q0,
                                                                                             phases[lab].qd0)
                  for lab in ("2", "4")}
    parts = {lab: abs(t.kinetic_energy_change) for lab, t in transitions.items()}
    parts.update({lab: abs(v) for lab, v in stance_dke.items()})
    total_work = float(sum(parts.values()))
    weight = m.total_mass * GRAVITY
    cot = total_work / (weight * sl)
    sm = selection_objective(transitions, stance_torque, geo.durations)
    metrics["min_stance_vertical_force"] = stance_min_force
    metrics["max_stance_friction_ratio"] = stance_friction
    metrics.update(_metrics(m, geo, phases, transitions, stance_dke, parts, total_work, vx_td, dl, closure_rel,
                            stance_torque))
    return GaitResult(decision=decision, complete=True, violations=viol, phases=phases, transitions=transitions,
                      total_work=total_work, cost_of_transport=cot, selection_objective=sm, metrics=metrics,
                      **common)


def _friction_ratio(fx: np.ndarray, fz: np.ndarray) -> float:
    """Largest |Fx| / Fz where the force is compressive (capped at 1e3; 0 if never compressive)."""
    ok = fz > 1e-6
    if not ok.any():
        return 0.0
    return float(min((np.abs(fx[ok]) / fz[ok]).max(), 1e3))


def _impulse_work(m, jump, qd_b, qd_a, foot) -> dict[str, float]:
    """Work of each impulse over the jump: impulse x mean of the before/after rates it acts on
    (exact for an impulse: velocities change linearly in time during it). Sums to the jump's
    kinetic-energy change."""
    imp: TransitionImpulses = jump.impulses
    rates = jump.columns.T @ (0.5 * (qd_b + qd_a))  # the rate each impulse acts on
    nj = len(m.joints)
    out = {j: float(imp.joints[j] * rates[i]) for i, j in enumerate(m.joints)}
    if foot is not None:
        out["foot_force"] = float(imp.force @ rates[nj:nj + 2])
        out["ankle"] = float(imp.ankle * rates[nj + 2])
    return out


def _stride_jumps(m, rows: list) -> list[tuple]:
    """``(impulses, kinetic-energy change, work by impulse, foot velocity before, after)`` of
    each jump ``(q, qd_before, qd_after, foot)`` (thesis; foot None at mid-flight).

    With the compiled kernel, all of a stride's jumps come from one C++ call (``kernel.jumps``:
    the same Pinocchio algorithms, CRBA, joint Jacobians, kinetic energy, centroidal momentum,
    and the same square / least-squares solves); otherwise, and as the reference it is tested
    against (tests/test_compiled_kernel.py), :meth:`QuadrupedModel._jump` per jump."""
    kernel = engine(m).kernel
    if not hasattr(kernel, "jumps"):
        out = []
        for q, qd_b, qd_a, foot in rows:
            jump = m._jump(q, qd_b, qd_a, foot)
            out.append((jump.impulses, jump.kinetic_after - jump.kinetic_before,
                        _impulse_work(m, jump, qd_b, qd_a, foot), jump.foot_before, jump.foot_after))
        return out
    const = _JUMP_CONSTANTS.get(m)
    if const is None:
        eng = engine(m)
        const = _JUMP_CONSTANTS[m] = (np.ascontiguousarray(m._P, dtype=float),
                                      np.ascontiguousarray(np.array(m.cmap.joint_columns), dtype=float),
                                      eng.sample_points["flight"], {"rear": 0, "front": 1, None: -1})
    P, JC, points, row_of = const
    Q = np.array([r[0] for r in rows])
    Vb = np.array([r[1] for r in rows])
    Va = np.array([r[2] for r in rows])
    X, H, Vf, E, W = kernel.jumps("flight", Q, Vb, Va, [row_of[r[3]] for r in rows], P, JC, points)
    joints = m.joints
    nj = len(joints)
    out = []
    for i, (_, _, _, foot) in enumerate(rows):
        x, w = X[i].tolist(), W[i].tolist()
        if foot is None:
            imp = TransitionImpulses(dict(zip(joints, x[:nj], strict=True)), None, None, H[i].copy())
            work = dict(zip(joints, w[:nj], strict=True))
            vf_b = vf_a = None
        else:
            imp = TransitionImpulses(dict(zip(joints, x[:nj], strict=True)), X[i, nj:nj + 2].copy(), x[nj + 2],
                                     np.zeros(3))
            work = dict(zip(joints, w[:nj], strict=True))
            work["foot_force"] = w[nj] + w[nj + 1]
            work["ankle"] = w[nj + 2]
            vf_b, vf_a = Vf[i, :2].copy(), Vf[i, 2:].copy()
        out.append((imp, float(E[i, 1] - E[i, 0]), work, vf_b, vf_a))
    return out


_JUMP_CONSTANTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # per model: P, JC, foot points, rows


def selection_objective(transitions: dict[str, TransitionResult], stance_torque: dict, durations: dict) -> float:
    """The gait-selection objective SM of eq. 3.10 (§3.2.6.1), step weights as in the text.

    SM = sum I_G^2 (joint and ankle impulses, all transitions) + sum c1 (I_Fx^2 + I_Fz^2)
    + sum c2 |I_Fx / I_Fz| + c3 |min I_Fz| + sum (G t_stance)^2, with c1 = 0.1 if
    I_Fx^2 + I_Fz^2 < 50^2 else 0.5; c2 = 0.1 if the ratio is < 0.65 else 500; c3 = 1e3 when a
    vertical impulse is negative, else 0. Interpretations (docs/formulation.md): the friction
    term uses |I_Fx| / max(I_Fz, 1e-3) capped at 1e3, and c3 multiplies the magnitude of the
    most negative vertical impulse so that the penalty ranks gaits by how tensile they are.
    """
    sm = 0.0
    min_iz = math.inf
    for t in transitions.values():
        sm += sum(v * v for v in t.impulses.joints.values())
        if t.foot is None:
            continue
        sm += t.impulses.ankle ** 2
        ix, iz = float(t.impulses.force[0]), float(t.impulses.force[1])
        sq = ix * ix + iz * iz
        sm += (0.1 if sq < 50.0 ** 2 else 0.5) * sq
        ratio = min(abs(ix) / max(iz, 1e-3), 1e3)
        sm += (0.1 if ratio < FRICTION else 500.0) * ratio
        min_iz = min(min_iz, iz)
    if min_iz < 0.0:
        sm += 1e3 * abs(min_iz)
    for lab, tq in stance_torque.items():
        for g in tq.values():
            sm += (g * durations[lab]) ** 2
    return float(sm)


def _metrics(m, geo, phases, transitions, stance_dke, parts, total_work, vx_td, dl, closure_rel, stance_torque):
    period = sum(geo.durations.values())
    stance_time = geo.durations["2"] + geo.durations["4"]
    # each foot impulse as Python floats once (the dicts below read them several times)
    forces = {lab: t.impulses.force.tolist() for lab, t in transitions.items() if t.impulses.force is not None}
    impulses = {lab: forces.get(lab) for lab in transitions}
    max_vert = max(((f[1], lab) for lab, f in forces.items()), key=lambda p: abs(p[0]))
    torques = [(abs(v), j, lab) for lab, t in transitions.items() for j, v in t.impulses.joints.items()]
    torques += [(abs(t.impulses.ankle), "ankle", lab) for lab, t in transitions.items() if t.impulses.ankle is not None]
    max_tq = max(torques)
    force_mag = {lab: math.hypot(f[0], f[1]) for lab, f in forces.items()}
    stance_work = {}
    for lab, tq in stance_torque.items():
        ((j, g),) = tq.items()
        c = m.coordinates.index("alpha2" if j == "hip_rear" else "alpha3")
        stance_work[lab] = {j: float(g * (phases[lab].q1[c] - phases[lab].q0[c]))}
    return {
        # the fixed point's end state (shooting grid) against the dense re-simulation (grid
        # samples_per_step times finer): an estimate of the integration error per phase
        "integration_error_estimate": dict(zip(phases, _integration_errors(phases.values()), strict=True)),
        "period": period, "stance_fraction": stance_time / period, "flight_fraction": 1.0 - stance_time / period,
        "impulse_forces": impulses, "impulse_force_magnitude": force_mag,
        "max_impulse_force_magnitude": max(force_mag.values()),
        "max_vertical_impulse": {"value": max_vert[0], "where": max_vert[1]},
        "max_impulsive_torque": {"value": max_tq[0], "joint": max_tq[1], "where": max_tq[2]},
        "stance_kinetic_energy_change": stance_dke,
        "work_shares": {lab: (v / total_work if total_work > 0 else math.nan) for lab, v in parts.items()},
        "work_parts": parts,
        "stance_active_work": stance_work,
        "touchdown_front_foot_vx": vx_td,
        "touchdown_ten_percent_rule": bool(abs(vx_td) <= 0.1 * abs(phases["1b"].qd1[0])),
        "midflight_angular_momentum_mismatch": dl, "midflight_closure_relative": closure_rel,
    }


def _integration_errors(phases) -> list[float]:
    """Per phase, the fixed point's end state (shooting grid) against the trajectory's
    (re-simulated on a grid ``samples_per_step`` times finer, or the same grid): the largest
    position change (m, rad) or velocity change times the duration (one vectorised pass)."""
    ps = list(phases)
    dq = np.abs(np.array([p.fixed_point.q1 for p in ps]) - np.array([p.q1 for p in ps])).max(axis=1)
    dv = np.abs(np.array([p.fixed_point.qd1 for p in ps]) - np.array([p.qd1 for p in ps])).max(axis=1)
    dv *= np.array([p.duration for p in ps])
    return np.maximum(dq, dv).tolist()


# ------------------------------------------------------------------------------ loading
@dataclass(frozen=True, eq=False)
class LoadedGait:
    """A gait read back from its JSON document (:func:`load_gait`): the document as ``data``
    and its arrays as numpy arrays under ``phases`` / ``transitions`` (keyed by label)."""

    data: dict
    phases: dict[str, dict]
    transitions: dict[str, dict]

    def __getattr__(self, name):
        try:
            return self.data[name]
        except KeyError as exc:
            raise AttributeError(name) from exc


def gait_document(gait) -> dict:
    """The JSON document (with trajectories) of a GaitResult, a LoadedGait, a dict or a path."""
    if isinstance(gait, GaitResult):
        return gait.to_dict(trajectories=True)
    if isinstance(gait, LoadedGait):
        return gait.data
    if isinstance(gait, dict):
        return gait
    return load_gait(gait).data


def load_gait(source: str | Path | dict) -> LoadedGait:
    """Read a gait JSON document (path, JSON text or dict) written by :meth:`GaitResult.to_json`."""
    if isinstance(source, dict):
        data = source
    else:
        text = None
        if isinstance(source, Path) or (isinstance(source, str) and not source.lstrip().startswith("{")):
            try:
                text = Path(source).read_text()
            except OSError as exc:
                raise PinospineError(f"source: cannot read gait file {str(source)!r}: {exc.strerror or exc}") from exc
        else:
            text = source
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise PinospineError(f"source: not a JSON gait document ({exc})") from exc
    if data.get("schema") != SCHEMA:
        raise PinospineError(f"source: expected schema {SCHEMA!r}, got {data.get('schema')!r}")
    arr = ("q0", "qd0", "q1", "qd1", "q", "qd_before", "qd_after")
    phases = {p["label"]: {k: (np.asarray(v) if k in arr else v) for k, v in p.items()} for p in data["phases"]}
    transitions = {t["label"]: {k: (np.asarray(v) if k in arr else v) for k, v in t.items()}
                   for t in data["transitions"]}
    return LoadedGait(data, phases, transitions)
