"""Re-check a gait JSON document independently: scipy's adaptive DOP853 on the sympy equations
of motion (tests/reference), impulses from the reference mass matrix and Jacobians, and the
work and cost of transport recomputed from the states alone. Used by several test modules."""

from __future__ import annotations

import numpy as np
from reference import lagrange
from scipy.integrate import solve_ivp


def ref_model(kind):
    return lagrange.get_model(kind, 0.4625 / 8) if kind == "articulated" else lagrange.get_model("rigid")


def _dissertation(ref, doc):
    """``ref`` whose hip torques also act with -G on the torso angle (Appendix B's DgsT, the
    document's non-physical torque mapping), written here from the mapping's definition."""
    import copy

    coords = doc["coordinates"]
    torso = {"hip_rear": "theta" if doc["kind"] == "rigid" else "theta1",
             "hip_front": "theta" if doc["kind"] == "rigid" else "theta2"}
    plain = ref.generalized_torques
    out = copy.copy(ref)

    def generalized_torques(torques=None):
        Q = plain(torques)
        for joint, g in (torques or {}).items():
            if joint in torso:
                Q[coords.index(torso[joint])] -= g
        return Q

    out.generalized_torques = generalized_torques
    return out


def recheck(doc: dict, atol_q: float = 1e-8, atol_qd: float = 1e-6) -> dict:
    """Assert that ``doc`` is internally consistent; return the recomputed totals (the
    document's ``formulation`` says how its joint torques act)."""
    physical = ref = ref_model(doc["kind"])
    if (doc.get("formulation") or {}).get("torque_mapping") == "dissertation":
        ref = _dissertation(ref, doc)
    n = len(doc["coordinates"])
    actuator = 0.0  # every actuator's absolute work, from the reference equations alone
    joint_work = 0.0  # the joint impulses' absolute work alone (cost "joint_work" adds the stances')
    for p in doc["phases"]:
        q0, qd0 = np.array(p["q0"]), np.array(p["qd0"])
        tq = p["torques"]
        if p["kind"] == "flight":
            def rhs(_t, x, tq=tq):
                return np.concatenate([x[n:], ref.flight_acceleration(x[:n], x[n:], tq)])
        else:
            foot = "front" if p["kind"] == "front_stance" else "rear"

            def rhs(_t, x, tq=tq, foot=foot):
                return np.concatenate([x[n:], ref.stance_acceleration(x[:n], x[n:], foot, tq)[0]])
        sol = solve_ivp(rhs, (0.0, p["duration"]), np.concatenate([q0, qd0]), method="DOP853", rtol=1e-12,
                        atol=1e-12, dense_output=p["kind"] != "flight")
        if p["kind"] != "flight":  # the stance hip torque's |power| integrated on a fine grid
            ((joint, g),) = tq.items()
            col = ref.generalized_torques({joint: 1.0})
            ts = np.linspace(0.0, p["duration"], 4001)
            power = np.abs(g * (col @ sol.sol(ts)[n:]))
            actuator += float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(ts)))
            joint_work += float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(ts)))
        np.testing.assert_allclose(sol.y[:n, -1], p["q1"], atol=atol_q, err_msg=p["label"])
        np.testing.assert_allclose(sol.y[n:, -1], p["qd1"], atol=atol_qd, err_msg=p["label"])
    total = 0.0
    absolute = actuator  # cost "absolute_power": the stances' part, then every impulse's |power| integrated
    ankle_actuated = actuator  # cost "absolute_power_ankle": the same, the ankle an actuator of its own
    for t in doc["transitions"]:
        q = np.array(t["q"])
        dqd = np.array(t["qd_after"]) - np.array(t["qd_before"])
        # (mid-flight joint impulses act physically under either mapping)
        gen = (ref if t["foot"] is not None else physical).generalized_torques(t["impulses"]["joints"])
        if t["foot"] is not None:
            gen = gen + ref.foot_jacobian(q, t["foot"]).T @ np.array(t["impulses"]["force"])
            lower = "alpha1" if t["foot"] == "rear" else "alpha4"
            torso = "theta" if doc["kind"] == "rigid" else ("theta1" if t["foot"] == "rear" else "theta2")
            col = np.zeros(n)
            col[doc["coordinates"].index(lower)] = col[doc["coordinates"].index(torso)] = 1.0
            gen = gen + col * t["impulses"]["ankle"]
            ankle_col = col
        # to 1e-7 of the jump's largest generalized impulse (1e-7 N*s below 1): the fixed points
        # meet their end configurations to 1e-10 (fixed_points.TOLERANCE), which leaves the two
        # flights' velocities at the mid-flight join unequal by ~1e-9 m/s, a linear momentum jump
        # the joint impulses cannot make (measured: 1.1e-7 kg*m/s vertical at min_stance_40ms's
        # articulated 6 m/s, 0.9 /s gait, whose flights at the join last 29 ms and 1 ms; M dqd's
        # largest entry 2.1 N*s)
        # (and measured again: 1.3e-7 N*s vertical at an absolute_power_searched gait, M dqd's
        # largest entry 0.08 N*s; the bound is also stated as a velocity, the flights' velocities
        # at the join equal to 1e-8 m/s, times the models' 24 kg)
        jump = ref.mass_matrix(q) @ dqd
        np.testing.assert_allclose(gen, jump, rtol=0,
                                   atol=max(1e-7 * max(1.0, float(np.abs(jump).max())), 1e-8 * 24.0),
                                   err_msg=t["label"])
        mean_rate = 0.5 * (np.array(t["qd_before"]) + np.array(t["qd_after"]))
        # through the impulse: every impulse delivered in proportion, fraction s in [0, 1], the
        # velocity qd_before + s M^-1 (generalized impulse) from the reference mass matrix; each
        # joint's |power| integrated over s on a fine grid (no closed form)
        s_grid = np.linspace(0.0, 1.0, 20001)
        qd_s = np.array(t["qd_before"])[None, :] + s_grid[:, None] * np.linalg.solve(ref.mass_matrix(q), gen)[None, :]
        joint_signed = 0.0
        for joint, imp in t["impulses"]["joints"].items():  # each joint impulse's work, |.|
            col = (ref if t["foot"] is not None else physical).generalized_torques({joint: 1.0})
            w = imp * float(col @ mean_rate)
            p_s = np.abs(imp * (qd_s @ col))
            absolute += float(np.sum(0.5 * (p_s[1:] + p_s[:-1]) * np.diff(s_grid)))
            ankle_actuated += float(np.sum(0.5 * (p_s[1:] + p_s[:-1]) * np.diff(s_grid)))
            actuator += abs(w)
            joint_work += abs(w)
            joint_signed += w
        dke = ref.kinetic_energy(q, np.array(t["qd_after"])) - ref.kinetic_energy(q, np.array(t["qd_before"]))
        np.testing.assert_allclose(dke, t["kinetic_energy_change"], atol=1e-8)
        if t["foot"] is not None:  # the ground's work (what the joints' leave of the energy change),
            actuator += max(dke - joint_signed, 0.0)  # charged to the actuators when positive
            absolute += max(dke - joint_signed, 0.0)
            # the ankle's |power| through the impulse (its rate on the lower leg's absolute angle)
            # and the foot force's work P . J (mean velocity) where positive, each on its own
            p_s = np.abs(t["impulses"]["ankle"] * (qd_s @ ankle_col))
            ankle_actuated += float(np.sum(0.5 * (p_s[1:] + p_s[:-1]) * np.diff(s_grid)))
            foot = float(np.array(t["impulses"]["force"]) @ (ref.foot_jacobian(q, t["foot"]) @ mean_rate))
            ankle_actuated += max(foot, 0.0)
        total += abs(dke)
    for p in doc["phases"]:
        if p["kind"] != "flight":
            total += abs(ref.kinetic_energy(np.array(p["q1"]), np.array(p["qd1"]))
                         - ref.kinetic_energy(np.array(p["q0"]), np.array(p["qd0"])))
    metrics = doc.get("metrics") or {}
    cost = (doc.get("formulation") or {}).get("cost")
    # (the samples' total variation against the fine quadrature: the samples miss a reversal of
    # the hip between two of them, ~1e-4 at one sample per step)
    if "joint_work" in metrics:
        np.testing.assert_allclose(metrics["actuator_work"], actuator, rtol=1e-3)
        np.testing.assert_allclose(metrics["joint_work"], joint_work, rtol=1e-3)
    elif "actuator_work" in metrics:  # a document from before the ground's positive work was charged
        np.testing.assert_allclose(metrics["actuator_work"], joint_work, rtol=1e-3)
    if "absolute_power_work" in metrics:
        np.testing.assert_allclose(metrics["absolute_power_work"], absolute, rtol=1e-3)
    if "absolute_power_ankle_work" in metrics:
        np.testing.assert_allclose(metrics["absolute_power_ankle_work"], ankle_actuated, rtol=1e-3)
    if cost in ("actuator_work", "joint_work", "absolute_power", "absolute_power_ankle"):
        total = {"actuator_work": actuator, "joint_work": joint_work, "absolute_power": absolute,
                 "absolute_power_ankle": ankle_actuated}[cost]
        np.testing.assert_allclose(total, doc["total_work"], rtol=1e-3)
        cot = total / (24.0 * 9.81 * doc["stride_length"])
        np.testing.assert_allclose(cot, doc["cost_of_transport"], rtol=1e-3)
        return {"total_work": total, "cost_of_transport": cot, "actuator_work": actuator,
                "absolute_power_work": absolute, "absolute_power_ankle_work": ankle_actuated}
    # (eq. 3.11's sum of |kinetic-energy changes|, each recomputed to ~1e-12 J: an optimum that
    # drives them all to zero, as eq. 3.11's do under the refinement, has a total of 1e-7 J, so
    # the comparison also allows 1e-10 J)
    np.testing.assert_allclose(total, doc["total_work"], rtol=1e-9, atol=1e-10)
    cot = total / (24.0 * 9.81 * doc["stride_length"])
    np.testing.assert_allclose(cot, doc["cost_of_transport"], rtol=1e-9, atol=1e-10 / (24.0 * 9.81))
    return {"total_work": total, "cost_of_transport": cot, "actuator_work": actuator, "absolute_power_work": absolute,
            "absolute_power_ankle_work": ankle_actuated}
