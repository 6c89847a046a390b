"""The ``absolute_power`` cost: every joint impulse booked at its actuator's ``∫ |power| dt``
through the impulse. Checked against the analytic law of one body braked and re-accelerated by
an impulse, against an independent integration through each impulse of a stored study gait
(tests/recheck.py: the reference equations' mass matrix, the velocities at every fraction of
the impulse, |power| by quadrature), and as an option that changes the cost and nothing else."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import numpy as np
import pytest

import pinospine as ps
from pinospine.energetics import impulse_powers, joint_columns, through_impulse
from pinospine.formulation import formulation as make_formulation

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("a, b", [(3.0, -2.0), (-1.5, 4.0), (2.0, 5.0), (-3.0, -0.5), (4.0, -4.0), (0.0, 2.0)])
def test_through_impulse_is_the_energy_a_springless_actuator_spends(a, b):
    """One rigid body of inertia J whose rate an impulse takes from a to b: where the rate keeps
    its sign the actuator's work is the kinetic-energy change; where it reverses, it first takes
    all of J a²/2 out and then puts J b²/2 in, and pays for both."""
    inertia = 0.7
    impulse = inertia * (b - a)
    h = through_impulse(a, b)[0]
    if a * b >= 0:
        expected = abs(0.5 * inertia * (b * b - a * a))
    else:
        expected = 0.5 * inertia * a * a + 0.5 * inertia * b * b
    assert abs(impulse) * h == pytest.approx(expected, rel=1e-13)
    # the mean-rate rule's |net work| is the same where the rate keeps its sign, less where it reverses
    net = abs(impulse * 0.5 * (a + b))
    assert (net == pytest.approx(abs(impulse) * h, rel=1e-13)) == (a * b >= 0)


def test_through_impulse_derivatives_match_central_differences():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=200) * 3, rng.normal(size=200) * 3
    h, ha, hb = through_impulse(a, b)
    e = 1e-6
    np.testing.assert_allclose(ha, (through_impulse(a + e, b)[0] - through_impulse(a - e, b)[0]) / (2 * e),
                               rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(hb, (through_impulse(a, b + e)[0] - through_impulse(a, b - e)[0]) / (2 * e),
                               rtol=1e-6, atol=1e-8)
    # continuous, with its derivatives, where the rate's sign changes at the start or the end
    for x in (1.0, -2.0):
        for lo, hi in (((-1e-12, x), (1e-12, x)), ((x, -1e-12), (x, 1e-12))):
            np.testing.assert_allclose(np.array(through_impulse(*lo)), np.array(through_impulse(*hi)), atol=1e-9)


def _cheapest(kind: str, speed: float) -> tuple[float, np.ndarray, dict]:
    """The cheapest feasible stored `common_grid` gait of ``kind`` at ``speed``."""
    best = None
    with gzip.open(ROOT / "docs" / "study" / "common_grid.jsonl.gz", "rt") as f:
        for line in f:
            r = json.loads(line)
            if (r["model"] == kind and r["speed"] == speed and r["feasible"] and r["stage"] == "optimisation"
                    and (best is None or r["cost_of_transport"] < best["cost_of_transport"])):
                best = r
    doc = json.loads(best["gait"])
    return best["stride_frequency"], np.asarray(doc["decision"], dtype=float), doc["formulation"]


@pytest.mark.parametrize("kind", ["rigid", "articulated"])
def test_absolute_power_changes_the_cost_only_and_rechecks_independently(kind):
    from recheck import recheck

    m = ps.load_model(kind)
    sf, x, form = _cheapest(kind, 6.0)
    a = ps.evaluate_gait(m, 6.0, sf, x, table=False, formulation=form)
    b = ps.evaluate_gait(m, 6.0, sf, x, table=False, formulation=make_formulation(form, cost="absolute_power"))
    assert a.formulation.cost == "actuator_work" and b.formulation.cost == "absolute_power"
    assert b.formulation.label().endswith("absolute-power CoT")
    assert a.complete and b.complete
    assert [(c.name, c.where, c.side, c.value) for c in a.constraint_values] == \
        [(c.name, c.where, c.side, c.value) for c in b.constraint_values]
    for lab in a.phases:
        np.testing.assert_array_equal(a.phases[lab].qd0, b.phases[lab].qd0)
    for key in ("actuator_work", "kinetic_energy_work", "joint_work", "absolute_power_work"):
        assert a.metrics[key] == b.metrics[key]
    assert a.total_work == a.metrics["actuator_work"] and b.total_work == b.metrics["absolute_power_work"]
    # the two measures differ exactly at the impulses that reverse a joint's rate: the study's
    # cheapest gaits have such impulses, and there the absolute power is the larger
    reversing = 0
    for t in b.transitions.values():
        cols = joint_columns(m, t.foot)
        rb, ra = cols.T @ t.qd_before, cols.T @ t.qd_after
        net = np.array([abs(t.work_by_joint[j]) for j in m.joints])
        through = np.abs(impulse_powers(m, t))
        keeps = rb * ra >= 0
        np.testing.assert_allclose(through[keeps], net[keeps], rtol=1e-12, atol=1e-12)
        assert np.all(through[~keeps] >= net[~keeps] - 1e-12)
        reversing += int((~keeps & (np.abs(through - net) > 1e-3)).sum())
    assert reversing > 0
    assert b.metrics["absolute_power_work"] > b.metrics["actuator_work"]
    # split by who spends it: every joint and the ground's charged push-off work, summing to the whole
    split = b.metrics["absolute_power_by_actuator"]
    assert set(split) == set(m.joints) | {"ground"} and min(split.values()) >= 0.0
    assert sum(split.values()) == pytest.approx(b.metrics["absolute_power_work"], rel=1e-12)
    out = recheck(json.loads(b.to_json()))  # every impulse integrated through, independently
    assert out["cost_of_transport"] == pytest.approx(b.cost_of_transport, rel=1e-4)
    assert out["absolute_power_work"] == pytest.approx(b.metrics["absolute_power_work"], rel=1e-4)


@pytest.mark.parametrize("kind", ["rigid", "articulated"])
def test_the_ankle_actuated_measure_books_the_ankle_and_the_foot_force_apart_and_rechecks(kind):
    """``absolute_power_ankle``: the ankle impulse through it and the foot force's positive work,
    each on its own, where ``absolute_power`` nets the two as the ground's work; the same stride
    otherwise, checked against tests/recheck.py's independent integration."""
    from recheck import recheck

    from pinospine.energetics import ankle_power

    m = ps.load_model(kind)
    sf, x, form = _cheapest(kind, 6.0)
    a = ps.evaluate_gait(m, 6.0, sf, x, table=False, formulation=make_formulation(form, cost="absolute_power"))
    b = ps.evaluate_gait(m, 6.0, sf, x, table=False, formulation=make_formulation(form, cost="absolute_power_ankle"))
    assert b.formulation.label().endswith("absolute-power CoT with the ankle actuated")
    assert [(c.name, c.where, c.value) for c in a.constraint_values] == \
        [(c.name, c.where, c.value) for c in b.constraint_values]
    assert b.total_work == b.metrics["absolute_power_ankle_work"] == a.metrics["absolute_power_ankle_work"]
    joints_a = {j: v for j, v in a.metrics["absolute_power_by_actuator"].items() if j in m.joints}
    joints_b = {j: v for j, v in b.metrics["absolute_power_ankle_by_actuator"].items() if j in m.joints}
    assert joints_a == pytest.approx(joints_b, rel=1e-12)
    split = b.metrics["absolute_power_ankle_by_actuator"]
    assert set(split) == set(m.joints) | {"ankle", "ground"} and min(split.values()) >= 0.0
    assert sum(split.values()) == pytest.approx(b.total_work, rel=1e-12)
    # never less than the netted booking: |x| + max(y, 0) >= max(x + y, 0) for each transition's two channels
    feet = [t for t in b.transitions.values() if t.foot is not None]
    for t in feet:
        foot, ankle_net = t.work_by_joint["foot_force"], t.work_by_joint["ankle"]
        assert abs(ankle_power(m, t)) >= abs(ankle_net) - 1e-12
        assert abs(ankle_power(m, t)) + max(foot, 0.0) >= max(foot + ankle_net, 0.0) - 1e-12
    assert b.total_work > a.total_work
    out = recheck(json.loads(b.to_json()))
    assert out["cost_of_transport"] == pytest.approx(b.cost_of_transport, rel=1e-4)
    assert out["absolute_power_ankle_work"] == pytest.approx(b.total_work, rel=1e-4)


def test_absolute_power_is_a_cost_choice_of_the_api_and_the_cli():
    assert "absolute_power" in make_formulation(cost="absolute_power").key()
    with pytest.raises(ValueError, match="absolute_power"):
        make_formulation(cost="metabolic")
    from pinospine.cli import build_parser

    args = build_parser().parse_args(["search", "--model", "rigid", "--speed", "7.5", "--stride-frequency", "1.5",
                                      "--cost", "absolute_power"])
    assert args.cost == "absolute_power"
    assert make_formulation().cost == "absolute_power_ankle"  # the default
    with pytest.raises(ValueError, match="'absolute_power_ankle'"):
        make_formulation(cost="ankle")
    args = build_parser().parse_args(["search", "--model", "rigid", "--speed", "7.5", "--stride-frequency", "1.5",
                                      "--cost", "absolute_power_ankle"])
    assert args.cost == "absolute_power_ankle"
