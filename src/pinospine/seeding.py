"""Constructive seeds: feasible bounding gaits built stance first (docs/seeding.md).

The full decision vector is hard to search from the built-in symmetric seed: its stance legs
vault and pull (negative ground force), and the ankle-impulse bound couples every transition.
This module builds a start from the physics instead, in four stages:

1. **Stances.** Front and rear stance are solved on their own (each depends only on its two
   waypoints and its hip torque, and not on the stride frequency). The stance leg is
   parametrised by the absolute lower-leg angle and the knee bend, the hip torque takes the
   sign ``sign(G) = -sign(bend)`` (a passive knee and ankle make the lower leg a two-force
   strut: ``F ~ -G / (l2 sin(phi_upper - phi_lower))``), and the boundary states are kept sane
   (COM velocity near the mean speed, bounded vertical velocity, angular momentum and joint
   rates, swing foot clear of the ground, COM height over the foot in a window).
2. **Assembly.** The two stances are joined: apex angles midway between front touchdown and
   rear lift-off, the fore leg swung forward at the apex, and the front foot plant scanned so
   that the extended flight 1b is long enough for the apex to sit above the COM at rear
   lift-off (with a guard against a collapsing 1a).
3. **Apex stage.** Nelder–Mead on the apex angles and the front foot plant (cheaply fixes the
   touchdown foot velocity and the mid-flight closure).
4. **Full stage.** Adaptive Nelder–Mead on every variable in scaled units (10 deg, 0.1 m,
   20 N*m) on ``violation_measure`` plus the 1a/1b duration guard and a plausibility penalty,
   stopping at the first gait that a fresh :func:`~pinospine.evaluate_gait` confirms feasible.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import dual_annealing, minimize

from . import _checks
from .constraints import joint_range_violations
from .decision import decision_size, torque_limit
from .errors import PinospineError
from .fixed_points import FixedPointTable, solve_fixed_point
from .formulation import LEGACY
from .formulation import formulation as make_formulation
from .gait import evaluate_gait
from .geometry import body_offsets
from .models import load_model, model_for
from .objective import BudgetedObjective, Stop
from .phases import simulate_phase
from .records import GaitResult

# ---------------------------------------------------------------- stance subproblem bounds
STANCE_MIN_FORCE = 60.0  # N, smallest vertical ground force along the stance
STANCE_FRICTION = 0.6  # |Fx| <= 0.6 Fz (the gait's bound is 0.65)
STANCE_MIN_DURATION = 0.02  # s
STANCE_VX_TOLERANCE = 0.4  # m/s, |COM vx - v| at both ends
STANCE_VZ = ((-2.5, 1.0), (-1.0, 2.5))  # m/s, COM vz window at the start and at the end
STANCE_MAX_MOMENTUM = 12.0  # kg*m^2/s, |L about the COM| at both ends
STANCE_MAX_RATE = 25.0  # rad/s, joint and pitch rates at both ends
STANCE_SWING_CLEARANCE = 0.015  # m, swing foot height along the stance
STANCE_COM_HEIGHT = (0.42, 0.48)  # m, COM height over the stance foot at both waypoints
# ---------------------------------------------------------------- plausibility (degrees)
PLAUSIBLE = {"torso": 35.0, "spine": 45.0, "thigh": 100.0, "shank": 110.0, "knee": 120.0}
MIN_EXTENDED = 0.02  # s, guard on the durations of 1a and 1b
INCOMPLETE = 100.0  # penalty offset of a stride that does not complete
SCALE = (10.0, 0.1, 20.0)  # full-stage units: deg per angle, m per foot_front, N*m per torque


@dataclass(frozen=True, eq=False)
class Stance:
    """A solved stance subproblem (:func:`solve_stance`).

    Attributes
    ----------
    foot : {"front", "rear"}
    start, end : ndarray
        Waypoint angles (thesis coordinates after x, z; rad): front stance 2 -> 3, rear 4 -> 1a.
    torque : float
        Constant hip torque of the stance (N*m, thesis sign).
    penalty : float
        Stance penalty (0: every stance bound met).
    z : ndarray
        The physical parameters (see :func:`stance_angles`).
    evaluations : int
    info : dict
        Duration (s), smallest Fz (N), friction ratio, COM velocities (m/s) and angular momenta
        (kg*m^2/s) at both ends.
    """

    foot: str
    start: np.ndarray
    end: np.ndarray
    torque: float
    penalty: float
    z: np.ndarray
    evaluations: int
    info: dict = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class SeedResult:
    """Outcome of :func:`constructive_seed`.

    Attributes
    ----------
    x : ndarray
        Decision vector with the two stance torques appended
        (``decision_names(model, with_torques=True)`` layout; rad, m, N*m).
    gait : GaitResult
        ``evaluate_gait(model, speed, stride_frequency, x, table=False)`` (fresh).
    feasible : bool
        ``gait.feasible`` (confirmed by the fresh evaluation, never by a warm one).
    evaluations : int
        Stance plus gait evaluations.
    wall_time : float
        s.
    stages : list of dict
        Per stage: ``name``, ``evaluations``, ``penalty`` (best), ``time`` (s) and extras.
    """

    x: np.ndarray
    gait: GaitResult
    feasible: bool
    evaluations: int
    wall_time: float
    stages: list[dict]


def _relu(a: float) -> float:
    return max(0.0, float(a))


# ---------------------------------------------------------------------------- stances
def _stance_layout(model, foot: str):
    """Indices (in the waypoint angle vector) of the stance lower leg, upper leg, the two
    swing-leg angles and the torso segment the stance leg hangs from; number of torso angles."""
    co = list(model.coordinates[2:])
    nt = 1 if model.kind == "rigid" else 2
    if foot == "front":
        lower, upper, swing = co.index("alpha4"), co.index("alpha3"), (co.index("alpha1"), co.index("alpha2"))
        torso = 0 if nt == 1 else co.index("theta2")
    else:
        lower, upper, swing = co.index("alpha1"), co.index("alpha2"), (co.index("alpha4"), co.index("alpha3"))
        torso = 0 if nt == 1 else co.index("theta1")
    return lower, upper, swing, torso, nt


def stance_angles(model, foot: str, z) -> tuple[np.ndarray, np.ndarray, float]:
    """Waypoint angles and hip torque of a stance from its physical parameters.

    Parameters
    ----------
    model : QuadrupedModel
    foot : {"front", "rear"}
    z : array_like
        Degrees, except the last entry (N*m)::

            [torso angles at the start (1 or 2), torso angles at the end (1 or 2),
             lower-leg absolute angle start, end, knee bend start, end,
             swing-leg angles start (2), end (2), |G|]

        The lower-leg angle is measured from the downward vertical, counter-clockwise positive
        (positive: foot ahead of the knee); the bend is upper minus lower absolute angle
        (negative: knee behind the lower leg). The swing-leg angles are the thesis angles of
        the other leg (lower, upper), relative to the torso.

    Returns
    -------
    start, end : ndarray
        Waypoint angles (rad), thesis layout.
    torque : float
        Hip torque (N*m): ``-sign(mean bend) * min(|G|, limit)`` (60 N*m; a derived robot's:
        :func:`pinospine.decision.torque_limit`).
    """
    lower, upper, swing, torso, nt = _stance_layout(model, foot)
    z = np.asarray(z, dtype=float)
    k = model.n - 2
    d = np.deg2rad
    a, b = np.zeros(k), np.zeros(k)
    a[:nt], b[:nt] = d(z[:nt]), d(z[nt:2 * nt])
    low_a, low_b, bend_a, bend_b = z[2 * nt:2 * nt + 4]
    i = 2 * nt + 4
    for w, low, bend in ((a, low_a, bend_a), (b, low_b, bend_b)):
        w[lower] = d(low) - w[torso]
        w[upper] = d(low + bend) - w[torso]
    a[swing[0]], a[swing[1]], b[swing[0]], b[swing[1]] = d(z[i:i + 4])
    bend = 0.5 * (bend_a + bend_b)
    torque = -math.copysign(min(abs(float(z[i + 4])), torque_limit(model)), bend if bend != 0 else -1.0)
    return a, b, float(torque)


def simulate_stance(model, foot: str, start, end, torque: float, speed: float, *,
                    table: FixedPointTable | None | bool = False) -> dict | None:
    """One stance from waypoint angles ``start`` to ``end`` with a constant hip torque.

    The stance lasts the time the COM needs to cover its travel at ``speed`` (as in the
    gait's closure). Returns ``None`` when the duration is under 8 ms or the fixed point
    fails, else a dict: ``duration`` (s), ``q0``, ``qd0``, ``q1``, ``qd1`` (thesis), ``fx``,
    ``fz`` (N, along the stance), ``v0``, ``v1`` (COM velocity, m/s), ``L0``, ``L1``
    (kg*m^2/s), ``com0``, ``com1`` (COM relative to the foot, m), ``swing_min`` (m).
    """
    phase = f"{foot}_stance"
    hip = "hip_front" if foot == "front" else "hip_rear"
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    ca, fa = body_offsets(model, start)
    cb, fb = body_offsets(model, end)
    qa = np.concatenate([-fa[foot], start])
    qb = np.concatenate([-fb[foot], end])
    duration = ((qb[0] + cb[0]) - (qa[0] + ca[0])) / speed
    if not duration > 0.008:
        return {"duration": duration}
    fp = solve_fixed_point(model, phase, qa, qb, duration, torques={hip: torque}, table=table, check_ground=False)
    if not fp.converged:
        return {"duration": duration}
    tr = simulate_phase(model, phase, qa, fp.qd0, duration, {hip: torque}, samples_per_step=1)
    swing = "rear" if foot == "front" else "front"
    q1, qd1 = tr.q[-1], tr.qd[-1]
    return {"duration": duration, "q0": qa, "qd0": fp.qd0, "q1": q1, "qd1": qd1,
            "fx": tr.ground_force[:, 0], "fz": tr.ground_force[:, 1],
            "v0": model.com_velocity(qa, fp.qd0), "v1": model.com_velocity(q1, qd1),
            "L0": float(model.momentum(qa, fp.qd0)[2]), "L1": float(model.momentum(q1, qd1)[2]),
            "com0": ca - fa[foot], "com1": cb - fb[foot],
            "swing_min": float(min(model.feet(q)[swing][1] for q in tr.q))}


def stance_penalty(s: dict | None, speed: float) -> float:
    """Penalty of a simulated stance (:func:`simulate_stance`); 0 when every stance bound holds.

    Terms (each a normalised excess): smallest Fz under 60 N (per 100 N), |Fx| over 0.6 Fz
    (per 100 N), duration under 20 ms (per 10 ms), |COM vx - v| over 0.4 m/s, COM vz outside
    [-2.5, 1] m/s at the start and [-1, 2.5] m/s at the end (per 0.5 m/s), |L| over
    12 kg*m^2/s (per 3), rates over 25 rad/s (per 5), swing foot under 15 mm (per 5 cm) and
    COM height over the foot outside [0.42, 0.48] m (per 5 cm). A stance that fails costs
    50 (+ up to 10 when its duration is under 8 ms).
    """
    if s is None or "fz" not in s:
        t = s["duration"] if s else 0.0
        return 50.0 + (0.0 if t > 0.008 else 10.0 * min((0.008 - t) / 0.008, 1.0))
    fz, fx = s["fz"], s["fx"]
    pen = _relu(STANCE_MIN_FORCE - fz.min()) / 100.0 + _relu(np.max(np.abs(fx) - STANCE_FRICTION * fz)) / 100.0
    pen += _relu(STANCE_MIN_DURATION - s["duration"]) / 0.01
    v0, v1 = s["v0"], s["v1"]
    pen += (_relu(abs(v0[0] - speed) - STANCE_VX_TOLERANCE) + _relu(abs(v1[0] - speed) - STANCE_VX_TOLERANCE)) / 0.5
    (lo0, hi0), (lo1, hi1) = STANCE_VZ
    pen += (_relu(lo0 - v0[1]) + _relu(v0[1] - hi0) + _relu(lo1 - v1[1]) + _relu(v1[1] - hi1)) / 0.5
    pen += (_relu(abs(s["L0"]) - STANCE_MAX_MOMENTUM) + _relu(abs(s["L1"]) - STANCE_MAX_MOMENTUM)) / 3.0
    pen += (_relu(np.max(np.abs(s["qd0"][2:])) - STANCE_MAX_RATE)
            + _relu(np.max(np.abs(s["qd1"][2:])) - STANCE_MAX_RATE)) / 5.0
    pen += _relu(STANCE_SWING_CLEARANCE - s["swing_min"]) / 0.05
    lo, hi = STANCE_COM_HEIGHT
    for c in (s["com0"], s["com1"]):
        pen += (_relu(lo - c[1]) + _relu(c[1] - hi)) / 0.05
    return float(pen)


def _stance_start(model, foot: str) -> tuple[np.ndarray, list[tuple[float, float]]]:
    """Physics-built start and box of the stance parameters (knee behind, G ~ +55 N*m)."""
    nt = 1 if model.kind == "rigid" else 2
    th = [0.0] * nt
    if foot == "front":
        leg, low_box, swing = [20.0, 0.0, -50.0, -50.0], [(-20.0, 35.0), (-45.0, 10.0)], [-45.0, -30.0]
    else:
        leg, low_box, swing = [25.0, 5.0, -50.0, -50.0], [(-10.0, 45.0), (-35.0, 20.0)], [40.0, 30.0]
    z0 = np.array(th + th + leg + swing + swing + [55.0])
    box = [(-30.0, 30.0)] * (2 * nt) + low_box + [(-70.0, 70.0)] * 2 + [(-90.0, 90.0)] * 4 + [(0.0, 60.0)]
    return z0, box


def solve_stance(model, foot: str, speed: float, *, rng: int = 0, budget: int = 2000,
                 table: FixedPointTable | None = None, anatomical: bool = False) -> Stance:
    """Solve one stance subproblem: a compressive stance with sane boundary states.

    Over the parameters of :func:`stance_angles`: adaptive Nelder–Mead from the physics-built
    start (knee behind the lower leg, G ~ +55 N*m; up to ``budget / 6`` evaluations, at most
    300), then from its mirror branch (knee ahead, G < 0), then dual annealing seeded with
    ``rng`` up to ``budget`` evaluations, then up to min(800, budget / 2) more for a
    Nelder–Mead polish; every step stops at penalty 0.

    Parameters
    ----------
    model : QuadrupedModel or str
    foot : {"front", "rear"}
    speed : float
        m/s.
    rng : int
    budget : int
        Stance evaluations (one fixed point plus one simulation each, ~2 ms compiled).
    table : FixedPointTable, optional
        Private in-memory table by default.
    anatomical : bool
        Keep to the joint ranges (:data:`pinospine.constraints.JOINT_RANGES`): only the knee
        branch a dog's leg has (rear stance: knee ahead of the lower leg, G < 0; front stance:
        knee behind, G > 0), and the ranges' excess at both waypoints added to the penalty.

    Returns
    -------
    Stance
    """
    m = load_model(model)
    foot = _checks.choice("foot", foot, ("front", "rear"))
    speed = _checks.positive("speed", speed)
    table = table if table is not None else FixedPointTable(None)
    z0, box = _stance_start(m, foot)
    nt = 1 if m.kind == "rigid" else 2
    if anatomical:  # the bend (upper minus lower absolute angle) keeps the leg's knee direction
        box[2 * nt + 2] = box[2 * nt + 3] = (0.0, 70.0) if foot == "rear" else (-70.0, 0.0)
    lo = np.array([b[0] for b in box])
    hi = np.array([b[1] for b in box])
    def value(z):
        z = np.clip(z, lo, hi)
        a, b, g = stance_angles(m, foot, z)
        pen = stance_penalty(simulate_stance(m, foot, a, b, g, speed, table=table), speed)
        if anatomical:
            pen += range_penalty(m, a, b)
        return pen, z.copy()

    # the budget moves stage by stage (obj.budget); a compressive, sane stance stops it
    obj = BudgetedObjective(value, int(budget), stop=lambda pen, _: pen <= 0.0)
    obj.best_result = z0.copy()  # the best stance parameters (clipped to the box)

    n = len(z0)
    span = 0.15 * (hi - lo)
    local = min(int(budget) // 6, 300)
    ahead = z0.copy()
    ahead[2 * nt + 2:2 * nt + 4] *= -1.0  # the other branch: knee ahead, G < 0
    starts = (z0, ahead)
    if anatomical:
        starts = (ahead,) if foot == "rear" else (z0,)
        obj.best_result = starts[0].copy()
    # a local look around the two physics-built starts first (usually close), then the global
    # annealer, then a Nelder–Mead polish of the best point
    for start in starts:
        if obj.best_f <= 0.0:
            break
        obj.budget = obj.count + local
        simplex = np.vstack([start] + [start + span[i] * np.eye(n)[i] for i in range(n)])
        try:
            minimize(obj, start, method="Nelder-Mead", options={"maxfev": 10 ** 9, "initial_simplex": simplex,
                                                                "xatol": 1e-3, "fatol": 1e-6, "adaptive": True})
        except Stop:
            pass
    if obj.best_f > 0.0:
        obj.budget = max(int(budget), obj.count + 1)
        try:
            dual_annealing(obj, box, x0=obj.best_result, maxfun=10 ** 9, seed=rng, no_local_search=True,
                           maxiter=10 ** 6)
        except Stop:
            pass
    if obj.best_f > 0.0:
        obj.budget = obj.count + min(800, max(int(budget) // 2, 1))
        try:
            minimize(obj, obj.best_result, method="Nelder-Mead",
                     options={"maxfev": 10 ** 9, "xatol": 1e-3, "fatol": 1e-6})
        except Stop:
            pass
    z = obj.best_result
    a, b, g = stance_angles(m, foot, z)
    s = simulate_stance(m, foot, a, b, g, speed, table=table)
    info = {}
    if s is not None and "fz" in s:
        ok = s["fz"] > 1e-6
        info = {"duration": float(s["duration"]), "min_force": float(s["fz"].min()),
                "friction": float(np.max(np.abs(s["fx"][ok]) / s["fz"][ok])) if ok.any() else math.inf,
                "com_velocity": (s["v0"].tolist(), s["v1"].tolist()), "momentum": (s["L0"], s["L1"])}
    return Stance(foot, a, b, g, float(obj.best_f), z, obj.count, info)


# ---------------------------------------------------------------------------- full gait
def range_penalty(model, *angle_sets) -> float:
    """Excess of waypoint angle sets (thesis angles after x, z; rad) over the joint ranges
    (:data:`pinospine.constraints.JOINT_RANGES`), in units of 10 degrees (0 inside)."""
    Q = np.zeros((len(angle_sets), model.n))
    Q[:, 2:] = np.asarray(angle_sets, dtype=float)
    out = joint_range_violations(model.coordinates, "", Q)
    return float(sum(abs(v - b) for _, v, b in out) / math.radians(10.0))


def plausibility(model, decision) -> float:
    """Excess of the waypoint angles over plausible ranges (degrees / 10; 0 when plausible).

    Limits (:data:`PLAUSIBLE`): each torso segment's pitch within +-35 deg, the spine bend
    |theta2 - theta1| within 45 deg, the thighs (alpha2, alpha3, relative to the torso
    perpendicular) within +-100 deg, the lower legs (alpha1, alpha4) within +-110 deg and the
    knee bends within +-120 deg. ``decision`` is the gait's decision vector (solved apex pitch).
    """
    co = list(model.coordinates[2:])
    k = len(co)
    x = np.rad2deg(np.asarray(decision, dtype=float)[:5 * k])
    p = PLAUSIBLE
    total = 0.0
    for w in range(5):
        a = dict(zip(co, x[w * k:(w + 1) * k], strict=True))
        th = [a[c] for c in co if c.startswith("theta")]
        total += sum(_relu(abs(t) - p["torso"]) for t in th)
        if len(th) == 2:
            total += _relu(abs(th[1] - th[0]) - p["spine"])
        total += sum(_relu(abs(a[c]) - p["thigh"]) for c in ("alpha2", "alpha3"))
        total += sum(_relu(abs(a[c]) - p["shank"]) for c in ("alpha1", "alpha4"))
        total += _relu(abs(a["alpha1"] - a["alpha2"]) - p["knee"]) + _relu(abs(a["alpha4"] - a["alpha3"]) - p["knee"])
    return total / 10.0


def gait_penalty(model, g: GaitResult, plausibility_weight: float = 1.0) -> float:
    """Search penalty of a gait: ``violation_measure`` (+100 when the stride does not complete)
    + the 1a/1b duration guard (per 10 ms under 20 ms) + ``plausibility_weight`` x
    :func:`plausibility`. 0 exactly for a feasible, plausible gait with 1a, 1b >= 20 ms."""
    val = g.violation_measure + (0.0 if g.complete else INCOMPLETE)
    dur = g.metrics.get("durations", {})
    val += sum(_relu(MIN_EXTENDED - float(dur.get(lab, 0.0))) / 0.01 for lab in ("1a", "1b"))
    if plausibility_weight:
        val += plausibility_weight * plausibility(model, g.decision)
    return float(val)


def assemble(model, speed: float, front: Stance, rear: Stance, t1b: float) -> np.ndarray:
    """A full decision vector (with torques) from two stances and the duration of 1b (s).

    The apex angles are the mean of front touchdown and rear lift-off, with the fore leg
    (alpha3, alpha4) swung forward of its touchdown angles by ``0.8 v t1b / 0.58`` rad; the
    front foot plant puts the COM at front touchdown ``v t1b`` ahead of the apex.
    """
    co = list(model.coordinates[2:])
    i3, i4 = co.index("alpha3"), co.index("alpha4")
    apex = 0.5 * (front.start + rear.end)
    swing = 0.8 * speed * t1b / 0.58
    apex[i3], apex[i4] = front.start[i3] + swing, front.start[i4] + swing
    c2, f2 = body_offsets(model, front.start)
    foot_front = speed * t1b - (c2 - f2["front"])[0]
    return np.concatenate([apex, front.start, front.end, rear.start, rear.end,
                           [foot_front, rear.torque, front.torque]])


class _Search(BudgetedObjective):
    """Gait evaluations in scaled variables around ``x0`` on a mask (:class:`BudgetedObjective`);
    remembers the best point, the best fresh-confirmed feasible point, and stops on budget or on
    a plausible feasible gait. ``best`` is the best penalty, ``x0`` the centre (re-centred by
    :func:`_nelder_mead`)."""

    def __init__(self, m, speed, sf, table, x0, free, budget, weight, progress, formulation=LEGACY):
        k = m.n - 2
        scale = np.concatenate([[math.radians(SCALE[0])] * (5 * k), [SCALE[1]], [SCALE[2]] * 2])[free]
        super().__init__(self._evaluate, budget, x0.copy(), free, scale, stop=lambda f, g: self._stop)
        self.m, self.speed, self.sf, self.table = m, speed, sf, table
        self.formulation, self.weight, self.progress = formulation, weight, progress
        self.free = free
        self.best_x = x0.copy()
        self.feasible = None  # (plausibility, x, fresh gait)
        self._stop = False

    x0 = property(lambda self: self.fixed, lambda self, v: setattr(self, "fixed", v))
    best = property(lambda self: self.best_f)

    def full(self, y) -> np.ndarray:
        x = super().full(y)
        x[-2:] = np.clip(x[-2:], -torque_limit(self.m), torque_limit(self.m))
        return x

    def _evaluate(self, x: np.ndarray):
        g = evaluate_gait(self.m, self.speed, self.sf, x, table=self.table, samples_per_step=1,
                          formulation=self.formulation)
        val = gait_penalty(self.m, g, self.weight)
        if g.feasible:
            fresh = evaluate_gait(self.m, self.speed, self.sf, x, table=False, formulation=self.formulation)
            if fresh.feasible:
                p = plausibility(self.m, fresh.decision)
                if self.feasible is None or p < self.feasible[0]:
                    self.feasible = (p, x, fresh)
                if p <= 0.0 or not self.weight:
                    self._stop = True
        return val, g

    def improved(self, f: float, x: np.ndarray, g) -> None:
        if self.progress:
            print(f"  {self.count:5d} penalty {f:.4f}", [(v.name, v.where, round(v.value, 3))
                                                        for v in g.violations][:4], flush=True)


def _nelder_mead(s: _Search, restarts: int = 4) -> None:
    """Adaptive Nelder–Mead from the search's best point, initial steps of 0.3 units,
    restarted (re-centred on the best point) while it improves and budget remains."""
    n = int(np.count_nonzero(s.free)) if s.free.dtype == bool else len(s.free)
    try:
        for _ in range(restarts):
            before = s.best
            s.x0 = s.best_x.copy()
            y0 = np.zeros(n)
            simplex = np.vstack([y0] + [y0 + 0.3 * np.eye(n)[i] for i in range(n)])
            minimize(s, y0, method="Nelder-Mead", options={"maxfev": 10 ** 9, "initial_simplex": simplex,
                                                           "xatol": 1e-4, "fatol": 1e-7, "adaptive": True})
            if not s.best < before - 1e-9:
                break
    except Stop:
        pass


def constructive_seed(model, speed: float, stride_frequency: float, *, rng: int = 0, budget: int = 2000,
                      progress: bool = False, formulation=None) -> SeedResult:
    """Build a (feasible, when it succeeds) bounding gait stance first (module docstring).

    Parameters
    ----------
    model : QuadrupedModel or str
    speed : float
        Mean forward speed (m/s).
    stride_frequency : float
        1/s.
    rng : int
        Seed of the stance annealers; the rest is deterministic.
    budget : int
        Full-gait evaluations for stages 2-4 (about 10-70 ms each compiled); each stance
        subproblem may also use up to ``budget`` (cheaper, ~2 ms) stance evaluations.
    progress : bool
        Print the improvements.
    formulation : Formulation, dict or None
        The modelling choices the seed must be feasible under (default: the default
        formulation). The seed is built and returned in the mean-speed layout (its stances'
        durations are kinematic), which is a stride of the free-timing formulation too
        (:func:`pinospine.decision.with_timing`); with joint ranges the stances keep each
        leg's knee direction.

    Returns
    -------
    SeedResult
        ``feasible`` only if a fresh ``evaluate_gait(..., table=False)`` of ``x`` is feasible.
    """
    form = replace(make_formulation(formulation), timing="mean_speed")
    m = model_for(load_model(model), form)  # the stances solve under the formulation's torque mapping
    speed = _checks.positive("speed", speed)
    sf = _checks.positive("stride_frequency", stride_frequency)
    if isinstance(rng, bool) or not isinstance(rng, int | np.integer):
        raise PinospineError(f"rng must be an integer seed, got {rng!r}")
    if isinstance(budget, bool) or not isinstance(budget, int | np.integer) or budget < 1:
        raise PinospineError(f"budget must be a positive integer, got {budget!r}")
    t0 = time.perf_counter()
    stages: list[dict] = []
    total = 0
    # (1) stances
    stances = {}
    for foot in ("front", "rear"):
        ts = time.perf_counter()
        st = solve_stance(m, foot, speed, rng=int(rng), budget=int(budget), anatomical=form.joint_limits)
        stances[foot] = st
        total += st.evaluations
        stages.append({"name": f"stance_{foot}", "evaluations": st.evaluations, "penalty": st.penalty,
                       "time": time.perf_counter() - ts, "torque": st.torque, **st.info})
        if progress:
            print(f"stance {foot}: penalty {st.penalty:.4f}, {st.evaluations} evaluations, G {st.torque:.1f}",
                  flush=True)
    table = FixedPointTable(None)
    # (2) assembly: scan the duration of 1b
    ts = time.perf_counter()
    weight = 1.0
    scan = []
    for t1b in (0.03, 0.05, 0.07, 0.09, 0.11, 0.13, 0.16, 0.2):
        x = assemble(m, speed, stances["front"], stances["rear"], t1b)
        g = evaluate_gait(m, speed, sf, x, table=table, samples_per_step=1, formulation=form)
        scan.append((gait_penalty(m, g, weight), t1b, x))
    val, t1b, x = min(scan, key=lambda s: s[0])
    total += len(scan)
    stages.append({"name": "assembly", "evaluations": len(scan), "penalty": val, "time": time.perf_counter() - ts,
                   "t1b": t1b})
    if progress:
        print(f"assembly: t1b {t1b} s, penalty {val:.4f}", flush=True)
    remaining = int(budget) - len(scan)
    # (3) apex angles + front foot plant
    k = m.n - 2
    base = decision_size(m)
    free = np.zeros(base + 2, dtype=bool)
    free[:k] = True
    free[5 * k] = True
    ts = time.perf_counter()
    s = _Search(m, speed, sf, table, x, free, min(max(remaining // 5, 1), 400), weight, progress, form)
    _nelder_mead(s, restarts=1)
    total += s.count
    remaining -= s.count
    stages.append({"name": "apex", "evaluations": s.count, "penalty": s.best, "time": time.perf_counter() - ts})
    found = s.feasible
    x = s.best_x if found is None else found[1]
    # (4) everything
    if (found is None or found[0] > 0.0) and remaining > 0:
        ts = time.perf_counter()
        s2 = _Search(m, speed, sf, table, x, np.ones(base + 2, dtype=bool), remaining, weight, progress, form)
        s2.feasible = found
        _nelder_mead(s2, restarts=10)
        total += s2.count
        stages.append({"name": "full", "evaluations": s2.count, "penalty": s2.best, "time": time.perf_counter() - ts})
        found = s2.feasible
        x = s2.best_x if found is None else found[1]
    gait = found[2] if found is not None else evaluate_gait(m, speed, sf, x, table=False, formulation=form)
    stages[-1]["plausibility"] = plausibility(m, gait.decision)
    stages[-1]["returned_penalty"] = gait_penalty(m, gait)  # fresh; may exceed the stage's best
    stages[-1]["durations"] = {lab: float(t) for lab, t in gait.metrics.get("durations", {}).items()}
    return SeedResult(x=np.asarray(x, dtype=float).copy(), gait=gait, feasible=bool(gait.feasible),
                      evaluations=total, wall_time=time.perf_counter() - t0, stages=stages)


__all__ = ["SeedResult", "Stance", "assemble", "constructive_seed", "gait_penalty", "plausibility",
           "simulate_stance", "solve_stance", "stance_angles", "stance_penalty"]

