"""The stride's geometry: its five waypoint configurations, the foot plants, the apex height
and the five phase durations, from the decision vector, before any dynamics
(docs/formulation.md, "Closure", steps 1-5, and "Formulation options").

The centre of mass starts at the apex ``(0, h)`` with zero vertical velocity and ends at
``(SL, h)``; the two halves of the extended flight move forward at one speed (the mean speed,
or with free timing the decision's ``v_extended``); phase 1b's free fall fixes ``h``, phase
1a's rise to the next apex fixes the rear foot plant. Under the mean-speed rule every other
phase lasts the time its centre of mass needs to advance at the mean speed; with free timing
the stances last the decision's ``T2``, ``T4`` and the gathered flight the rest of the period.
Either way the durations add up to exactly ``1/SF``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .constraints import CONSTRAINTS, Check
from .cycle import WAYPOINTS
from .models import GRAVITY, QuadrupedModel
from .phases import engine
from .records import Violation


@dataclass
class StrideGeometry:
    """Waypoint configurations and durations of a stride (before any dynamics).

    ``configs``: waypoint label -> thesis configuration (m, rad); ``durations``: phase label ->
    s; ``apex_height``: centre-of-mass height at the apex (m); ``foot_front`` / ``foot_rear``:
    the foot plants (m, x of the ground point); ``footholds``: stance label -> ``[x, 0]``;
    ``phase_speeds``: phase label -> mean forward centre-of-mass speed over the phase (m/s).
    """

    configs: dict[str, np.ndarray]
    durations: dict[str, float]
    apex_height: float
    foot_front: float
    foot_rear: float
    violations: list[Violation]
    footholds: dict[str, np.ndarray] = field(default_factory=dict)  # stance label -> foot point [x, 0] (m)
    phase_speeds: dict[str, float] = field(default_factory=dict)  # phase label -> mean forward COM speed (m/s)
    checks: list[Check] = field(default_factory=list)  # every geometric check, satisfied or not


def body_offsets(model: QuadrupedModel, angles: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Centre of mass and both feet ``[x, z]`` (m) of the body at ``angles`` with its base point
    at the origin."""
    q = np.concatenate([[0.0, 0.0], angles])
    return model._com_and_feet(q)


def body_offsets_of(model: QuadrupedModel, angle_sets) -> list[tuple[np.ndarray, dict[str, np.ndarray]]]:
    """:func:`body_offsets` of several angle sets from one kernel call (``kernel.com_and_points``)."""
    eng = engine(model)
    Q = np.zeros((len(angle_sets), model.n))
    Q[:, 2:] = angle_sets
    C, P = eng.kernel.com_and_points("flight", Q @ model._P.T, eng.sample_points["flight"])
    return [(C[i, 0:3:2], {"rear": P[i, 0:3:2], "front": P[i, 3:6:2]}) for i in range(len(Q))]


def stride_geometry(model: QuadrupedModel, speed: float, stride_frequency: float,
                    angles: dict[str, np.ndarray], foot_front: float,
                    timing: tuple[float, float, float] | None = None) -> StrideGeometry:
    """Place the five waypoints and time the five phases (formulation, docs/formulation.md).

    Parameters
    ----------
    model : QuadrupedModel
    speed, stride_frequency : float
        Mean speed v (m/s) and SF (1/s).
    angles : dict
        Waypoint label -> its thesis angles (rad).
    foot_front : float
        Front foot plant, forward of the apex centre of mass (m).
    timing : (T2, T4, v_extended), optional
        Free timing: the front and rear stance durations (s) and the extended flight's forward
        centre-of-mass speed (m/s). The extended flight then flies at ``v_extended`` (both
        halves: linear momentum still matches at the apex), the stances last ``T2`` and ``T4``,
        and the gathered flight takes up the rest of the period ``1/SF`` (its forward speed
        follows). None: every phase lasts its centre-of-mass travel at the mean speed.
    """
    sl = speed / stride_frequency
    v = speed if timing is None else timing[2]  # the extended flight's forward speed
    g = GRAVITY
    viol: list[Violation] = []
    # (x, z) of each waypoint's centre of mass and feet relative to its base point, as floats
    # (the arithmetic below is on scalars: a few dozen 2-vector numpy operations cost more)
    c, f = {}, {}
    for w, (cw, fw) in zip(WAYPOINTS, body_offsets_of(model, [angles[w] for w in WAYPOINTS]), strict=True):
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
    checks = [Check("apex_height", "1a", "lower", float(rise), CONSTRAINTS["apex_height"].bound)]
    if rise <= 0.0:  # strictly above: the rise takes a positive time
        viol.append(Violation("apex_height", "1a", float(rise), CONSTRAINTS["apex_height"].bound))
        t1a = 0.0
    else:
        t1a = math.sqrt(2.0 * rise / g)
    com1a_x = sl - v * t1a
    foot_rear = com1a_x - (c["1a"][0] - f["1a"]["rear"][0])
    base1a = (foot_rear - f["1a"]["rear"][0], 0.0 - f["1a"]["rear"][1])
    base4 = (foot_rear - f["4"]["rear"][0], 0.0 - f["4"]["rear"][1])
    com4_x = base4[0] + c["4"][0]
    if timing is None:
        durations = {"1b": t1b, "2": (com3_x - com2[0]) / v, "3": (com4_x - com3_x) / v,
                     "4": (com1a_x - com4_x) / v, "1a": t1a}
    else:  # the period is exactly 1/SF: the gathered flight lasts what the other phases leave
        t2, t4 = timing[0], timing[1]
        durations = {"1b": t1b, "2": t2, "3": 1.0 / stride_frequency - t1b - t2 - t4 - t1a, "4": t4, "1a": t1a}
    shortest, longest = CONSTRAINTS["duration"], CONSTRAINTS["duration_limit"]
    for label, t in durations.items():
        checks += [Check("duration", label, "lower", float(t), shortest.bound),
                   Check("duration_limit", label, "upper", float(t), longest.bound)]
        if shortest.violated(t):
            viol.append(Violation("duration", label, float(t), shortest.bound))
        elif longest.violated(t):  # (a stride whose phase would take minutes to integrate)
            viol.append(Violation("duration_limit", label, float(t), longest.bound))
    configs = {w: np.concatenate([b, angles[w]]) for w, b in
               (("1b", base1b), ("2", base2), ("3", base3), ("4", base4), ("1a", base1a))}
    speeds = {"1b": v, "2": (com3_x - com2[0]) / durations["2"] if durations["2"] > 0 else math.nan,
              "3": (com4_x - com3_x) / durations["3"] if durations["3"] > 0 else math.nan,
              "4": (com1a_x - com4_x) / durations["4"] if durations["4"] > 0 else math.nan, "1a": v}
    if timing is not None:  # (under the mean-speed rule every phase advances at v by construction)
        ahead = CONSTRAINTS["forward_travel"]
        for label, u in speeds.items():
            checks.append(Check("forward_travel", label, "lower", float(u), ahead.bound))
            if math.isfinite(u) and ahead.violated(u):
                viol.append(Violation("forward_travel", label, float(u), ahead.bound))
    return StrideGeometry(configs, durations, float(h), float(foot_front), float(foot_rear), viol,
                          {"2": np.array([foot_front, 0.0]), "4": np.array([foot_rear, 0.0])}, speeds, checks)



__all__ = ["StrideGeometry", "body_offsets", "body_offsets_of", "stride_geometry"]
