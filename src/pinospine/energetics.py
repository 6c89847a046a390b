"""Energetics of a stride (eqs. 3.10-3.12): the gait-selection objective SM, the work and cost
of transport and the metrics reported beside them (docs/formulation.md, "Energetics").
"""

from __future__ import annotations

import math

import numpy as np

from .constraints import FRICTION, IMPULSE_LIMIT
from .records import TransitionResult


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
        sm += (0.1 if sq < IMPULSE_LIMIT ** 2 else 0.5) * sq
        ratio = min(abs(ix) / max(iz, 1e-3), 1e3)
        sm += (0.1 if ratio < FRICTION else 500.0) * ratio
        min_iz = min(min_iz, iz)
    if min_iz < 0.0:
        sm += 1e3 * abs(min_iz)
    for lab, tq in stance_torque.items():
        for g in tq.values():
            sm += (g * durations[lab]) ** 2
    return float(sm)


def stride_metrics(m, geo, phases, transitions, stance_dke, parts, total_work, vx_td, dl, closure_rel, stance_torque):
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
        work = g * (phases[lab].q1[c] - phases[lab].q0[c])
        extra = m._torso_extra.get(j)  # the dissertation's torque mapping: -G on the torso angle too
        if extra is not None:
            work += g * float(extra @ (phases[lab].q1 - phases[lab].q0))
        stance_work[lab] = {j: float(work)}
    return {
        # the fixed point's end state (shooting grid) against the dense re-simulation (grid
        # samples_per_step times finer): an estimate of the integration error per phase
        "integration_error_estimate": dict(zip(phases, integration_errors(phases.values()), strict=True)),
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


def contact_work(m, t: TransitionResult) -> float:
    """The work of the ground's impulses at one transition (J): the foot force's and the ankle
    impulse's, i.e. the transition's kinetic-energy change less its joint impulses' work (0 at
    mid-flight)."""
    return float(sum(v for j, v in t.work_by_joint.items() if j not in m.joints))


def actuator_work(m, phases, transitions, stance_torque) -> tuple[float, dict[str, float], float]:
    """The absolute work of every actuator over the stride (J) and its parts by transition and
    stance (the ``cost="actuator_work"`` measure, docs/formulation.md "The cost of transport's
    measure"): at each transition the sum over joints of |impulse x mean of the before/after
    rates it acts on|, plus the ground's work there when it is positive; in each stance |G|
    times the total variation of the angle the hip torque acts on (its power ``G (e + extra) .
    qd``; the dissertation mapping's ``-G`` on the torso included) over the trajectory samples
    -- exact for a constant torque wherever the angle's rate keeps its sign between samples.

    The ground is passive: a pinned foot can only take energy out. In the impulsive model,
    though, a lift-off impulse acts while the foot's velocity jumps from zero, so the mean-rate
    rule books part of the push-off's energy to the ground's force (and ankle) impulse; in the
    real, finite push-off the foot stays on the ground and that energy comes from the leg's
    actuators. Returns ``(total, parts, charged)``, ``charged`` that ground work (J): ``total -
    charged`` is the joint impulses' and stance torques' work alone (``cost="joint_work"``,
    which an optimiser games by moving the push-off's energy into the ground's impulses)."""
    parts: dict[str, float] = {}
    charged = 0.0
    for lab, t in transitions.items():
        ground = max(contact_work(m, t), 0.0)
        charged += ground
        parts[lab] = float(sum(abs(t.work_by_joint[j]) for j in m.joints)) + ground
    for lab, tq in stance_torque.items():
        ((j, g),) = tq.items()
        column = m.torque_vector({j: 1.0})  # generalised force of a unit torque (mapping included)
        angle = phases[lab].trajectory.q @ column
        parts[lab] = float(abs(g) * np.abs(np.diff(angle)).sum())
    return float(sum(parts.values())), parts, charged


def joint_columns(m, foot) -> np.ndarray:
    """The thesis generalized-force columns ``(n, joints)`` of a transition's joint impulses (the
    stance transitions' under the dissertation mapping include its ``-G`` on the torso): each
    joint impulse acts on the rate ``columns.T @ qd``."""
    return np.asarray(m._stance_joint_columns if foot is not None else m.cmap.joint_columns, dtype=float)


def through_impulse(a, b):
    """``h = ∫_0^1 |a + s (b - a)| ds`` and its partial derivatives ``(h, dh/da, dh/db)``,
    elementwise: the mean absolute rate a joint impulse acts on while its rate moves linearly
    from ``a`` (before) to ``b`` (after), as it does during an impulse (every impulse of a
    transition shares one time profile, so every velocity is affine in the impulse delivered).

    ``|a + b| / 2`` where the rate keeps its sign; ``(a² + b²) / (2 |b - a|)`` where it
    reverses: the actuator first takes the energy out, then puts it back, and pays for both.
    Continuous with its first derivatives except at ``a = b = 0`` (h = 0 there)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    same = a * b >= 0.0
    d = b - a
    ad = np.where(same, 1.0, np.abs(d))  # |b - a| > 0 wherever the rate reverses
    sq = a * a + b * b
    sgn = np.sign(a + b)
    h = np.where(same, 0.5 * np.abs(a + b), sq / (2.0 * ad))
    corr = sq * np.sign(d) / (2.0 * ad * ad)
    ha = np.where(same, 0.5 * sgn, a / ad + corr)
    hb = np.where(same, 0.5 * sgn, b / ad - corr)
    return h, ha, hb


def impulse_powers(m, t: TransitionResult) -> np.ndarray:
    """Each joint impulse's ``I_j h_j`` at one transition (J, signed as the impulse): its
    absolute value is the joint actuator's absolute work through the impulse
    (:func:`through_impulse`; the ``cost="absolute_power"`` measure's transition terms)."""
    cols = joint_columns(m, t.foot)
    a = cols.T @ np.asarray(t.qd_before, dtype=float)
    b = cols.T @ np.asarray(t.qd_after, dtype=float)
    imp = np.array([t.impulses.joints[j] for j in m.joints])
    return imp * through_impulse(a, b)[0]


def absolute_power(m, phases, transitions, stance_torque,
                   act_parts=None) -> tuple[float, dict[str, float], dict[str, float]]:
    """Every actuator's ``∫ |power| dt`` over the stride (J), its parts by transition and stance,
    and the same split by who spends it (the ``cost="absolute_power"`` measure, docs/formulation.md
    "The cost of transport's measure"): at each transition the sum over joints of ``|I_j| ∫_0^1
    |rate(s)| ds`` with the rate moving linearly through the impulse (:func:`through_impulse`),
    plus the ground's work there when positive, as in :func:`actuator_work`; in each stance the
    hip torque's absolute work, :func:`actuator_work`'s (``act_parts``, computed when not given).
    Returns ``(total, parts, by_actuator)``, ``by_actuator`` keyed by joint (its impulses, and for
    a stance hip its torque over the stance) and ``"ground"`` (the charged positive ground work);
    both splits sum to the total.

    It differs from :func:`actuator_work` only where an impulse reverses a joint's rate: the
    mean-rate rule books ``|I (a + b) / 2|``, the net of the negative work before the reversal
    and the positive work after it, as a lossless spring at the joint would make it; with no
    spring in the model the actuator does both."""
    if act_parts is None:
        act_parts = actuator_work(m, phases, transitions, stance_torque)[1]
    parts: dict[str, float] = {}
    by = dict.fromkeys(m.joints, 0.0)
    by["ground"] = 0.0
    for lab, t in transitions.items():
        ground = max(contact_work(m, t), 0.0)
        powers = np.abs(impulse_powers(m, t)).tolist()
        for j, v in zip(m.joints, powers, strict=True):
            by[j] += v
        by["ground"] += ground
        parts[lab] = float(sum(powers)) + ground
    for lab, tq in stance_torque.items():
        ((j, _g),) = tq.items()
        parts[lab] = act_parts[lab]
        by[j] += act_parts[lab]
    return float(sum(parts.values())), parts, by


def ankle_column(m, foot: str) -> np.ndarray:
    """The thesis generalized-force column of a unit ankle impulse at ``foot`` (constant: the
    stance lower leg's absolute angle, its torso segment's angle plus its leg angle), built once
    per model; the ankle's rate is ``column @ qd``."""
    cache = m.__dict__.setdefault("_ankle_columns_thesis", {})
    if foot not in cache:
        cache[foot] = np.array(m.impulse_columns(np.zeros(m.n), foot)[:, -1], dtype=float)
    return cache[foot]


def ankle_power(m, t: TransitionResult) -> float:
    """The ankle impulse's ``I h`` at a stance transition (J, signed as the impulse): ``I`` times
    the lower leg's mean absolute rate through the impulse (:func:`through_impulse`); its
    absolute value is the ankle actuator's absolute work there (``cost="absolute_power_ankle"``)."""
    col = ankle_column(m, t.foot)
    a = float(col @ np.asarray(t.qd_before, dtype=float))
    b = float(col @ np.asarray(t.qd_after, dtype=float))
    return float(t.impulses.ankle * through_impulse(a, b)[0])


def absolute_power_ankle(m, phases, transitions, stance_torque, act_parts=None,
                         netted=None) -> tuple[float, dict[str, float], dict[str, float]]:
    """:func:`absolute_power` with the ankle impulse booked as an actuator's (the
    ``cost="absolute_power_ankle"`` measure, the default; docs/formulation.md "The cost of
    transport's measure"): at each stance transition the ankle's ``|I| ∫_0^1 |rate(s)| ds``
    (:func:`ankle_power`) and the foot force's work where positive, each on its own, instead of
    the two netted as the ground's work.

    Why: the dissertation adds the ankle impulse as the toe-off of the metatarsophalangeal joint's
    muscles (§3.1.7.3), an actuator; and a passive ground under a point foot can take energy out
    but not put it in, so a positive ankle work cannot pay for the foot force's loss (at a
    touchdown) nor a negative one refund the foot force's push (at a lift-off). Netting the two
    is the mean-rate rule's loophole again, between two channels of one contact; the cheapest
    gaits under :func:`absolute_power` use it (docs/study.md, "The ground ledger").
    Returns ``(total, parts, by_actuator)`` as :func:`absolute_power`, ``by_actuator`` with
    ``"ankle"`` and ``"ground"`` (the foot force's positive work). ``netted``: the
    :func:`absolute_power` of the same stride, whose joint terms are these (reused, not computed
    again: the evaluation reports both)."""
    if netted is None:
        netted = absolute_power(m, phases, transitions, stance_torque, act_parts)
    _total, n_parts, n_by = netted
    parts: dict[str, float] = {}
    by = {j: n_by[j] for j in m.joints}  # every joint's impulses and stance torque, as netted
    by["ankle"] = 0.0
    by["ground"] = 0.0
    for lab, t in transitions.items():
        part = n_parts[lab] - max(contact_work(m, t), 0.0)  # the joints' impulses alone
        if t.foot is not None:
            ankle = abs(ankle_power(m, t))
            push = max(float(t.work_by_joint["foot_force"]), 0.0)
            by["ankle"] += ankle
            by["ground"] += push
            part += ankle + push
        parts[lab] = part
    for lab in stance_torque:
        parts[lab] = n_parts[lab]
    return float(sum(parts.values())), parts, by


def integration_errors(phases) -> list[float]:
    """Per phase, the fixed point's end state (shooting grid) against the trajectory's
    (re-simulated on a grid ``samples_per_step`` times finer, or the same grid): the largest
    position change (m, rad) or velocity change times the duration (one vectorised pass)."""
    ps = list(phases)
    dq = np.abs(np.array([p.fixed_point.q1 for p in ps]) - np.array([p.q1 for p in ps])).max(axis=1)
    dv = np.abs(np.array([p.fixed_point.qd1 for p in ps]) - np.array([p.qd1 for p in ps])).max(axis=1)
    dv *= np.array([p.duration for p in ps])
    return np.maximum(dq, dv).tolist()



__all__ = ["absolute_power", "absolute_power_ankle", "actuator_work", "ankle_column", "ankle_power", "contact_work",
           "impulse_powers",
           "integration_errors", "joint_columns", "selection_objective", "stride_metrics", "through_impulse"]
