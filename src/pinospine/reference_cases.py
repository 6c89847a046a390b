"""Reference cases from the literature, rebuilt on the package's own phases.

:func:`formalsky_bound` is the verification case of §3.1.5 / §3.1.6: Formal'sky, Chevallereau
and Perrin's low-speed bound (1.2 m/s) — a rear stance from ``t = 0`` to ``T`` and a front
stance from ``T`` to ``2T``, joined by instantaneous double supports, with the configurations
of Tables 3.2 (rigid) and 3.4 (articulated). The tables use clockwise-positive angles; here
every angle changes sign (CONVENTIONS §1), so for instance ``alpha1(0) = -10°`` becomes +10°.

What the dissertation leaves open, decided here (docs/formulation.md):
- both stances are passive (no joint torque), as in Formal'sky's ballistic gait;
- both feet touch the ground at ``t = 0, T, 2T`` (double support), which fixes the height;
- each stance lasts the time the base needs to cover its forward displacement at the speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _checks
from .fixed_points import FixedPoint, solve_fixed_point
from .models import QuadrupedModel, load_model
from .phases import Trajectory, simulate_phase


@dataclass(frozen=True, eq=False)
class ReferenceStance:
    """One stance of a reference case."""

    phase: str
    fixed_point: FixedPoint
    trajectory: Trajectory


def formalsky_configurations(model: QuadrupedModel) -> tuple[np.ndarray, np.ndarray]:
    """Thesis angles (n-2,) at ``t = 0`` (= ``2T``) and ``t = T`` of Tables 3.2 / 3.4."""
    deg = np.deg2rad
    a1_0, a2_0 = deg(-10.0), deg(-20.0)  # tables, clockwise positive
    table_0 = [a1_0, a2_0, -a1_0, -a2_0]
    a1_T, a2_T = -a2_0, -a1_0  # alpha1(T) = -alpha2(0), alpha2(T) = -alpha1(0)
    table_T = [a1_T, a2_T, -a1_T, -a2_T]  # alpha3(T) = -alpha1(T), alpha4(T) = -alpha2(T)
    torso = [0.0] if model.kind == "rigid" else [0.0, 0.0]
    return (np.array(torso + [-a for a in table_0]), np.array(torso + [-a for a in table_T]))


def formalsky_bound(model: QuadrupedModel | str = "rigid", speed: float = 1.2) -> list[ReferenceStance]:
    """Solve and simulate the two stances of Formal'sky's bound at ``speed`` (m/s).

    Returns the rear stance (``0..T``) and the front stance (``T..2T``), each with its fixed
    point and dense trajectory (ground force included).
    """
    model = load_model(model)
    speed = _checks.positive("speed", speed)
    ang0, angT = formalsky_configurations(model)
    q0 = np.concatenate([[0.0, 0.0], ang0])
    q0[1] -= model.feet(q0)["rear"][1]  # both feet on the ground (the table is symmetric)
    qT = np.concatenate([[0.0, 0.0], angT])
    qT[:2] += model.feet(q0)["rear"] - model.feet(qT)["rear"]
    q2T = np.concatenate([[0.0, 0.0], ang0])
    q2T[:2] += model.feet(qT)["front"] - model.feet(q2T)["front"]
    duration = (qT[0] - q0[0]) / speed
    out = []
    for phase, a, b in (("rear_stance", q0, qT), ("front_stance", qT, q2T)):
        fp = solve_fixed_point(model, phase, a, b, duration, table=False)
        tr = simulate_phase(model, phase, a, fp.qd0, duration)
        out.append(ReferenceStance(phase, fp, tr))
    return out
