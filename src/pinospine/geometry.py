"""The stride's geometry: its five waypoint configurations, the foot plants, the apex height
and the five phase durations, from the decision vector, before any dynamics
(docs/formulation.md, "Closure", steps 1-5).

The centre of mass starts at the apex ``(0, h)`` with zero vertical velocity and ends at
``(SL, h)``; every phase lasts the time its centre of mass needs to advance at the mean speed,
so the durations add up to exactly ``1/SF``; phase 1b's free fall fixes ``h``, phase 1a's
rise to the next apex fixes the rear foot plant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .constraints import CONSTRAINTS
from .cycle import WAYPOINTS
from .models import GRAVITY, QuadrupedModel
from .phases import engine
from .records import Violation


@dataclass
class StrideGeometry:
    """Waypoint configurations and durations of a stride (before any dynamics)."""

    configs: dict[str, np.ndarray]
    durations: dict[str, float]
    apex_height: float
    foot_front: float
    foot_rear: float
    violations: list[Violation]
    footholds: dict[str, np.ndarray] = field(default_factory=dict)  # stance label -> foot point [x, 0] (m)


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
                    angles: dict[str, np.ndarray], foot_front: float) -> StrideGeometry:
    """Place the five waypoints and time the five phases (formulation, docs/formulation.md)."""
    v, sl = speed, speed / stride_frequency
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
    durations = {"1b": t1b, "2": (com3_x - com2[0]) / v, "3": (com4_x - com3_x) / v,
                 "4": (com1a_x - com4_x) / v, "1a": t1a}
    shortest = CONSTRAINTS["duration"]
    for label, t in durations.items():
        if shortest.violated(t):
            viol.append(Violation("duration", label, float(t), shortest.bound))
    configs = {w: np.concatenate([b, angles[w]]) for w, b in
               (("1b", base1b), ("2", base2), ("3", base3), ("4", base4), ("1a", base1a))}
    return StrideGeometry(configs, durations, float(h), float(foot_front), float(foot_rear), viol,
                   {"2": np.array([foot_front, 0.0]), "4": np.array([foot_rear, 0.0])})



__all__ = ["StrideGeometry", "body_offsets", "body_offsets_of", "stride_geometry"]
