"""The cyclic stride: end to end, JSON re-checked by an independent integrator, bookkeeping laws."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from recheck import recheck

import pinospine as ps
from pinospine.formulation import LEGACY

REFERENCE_POINT = {"rigid": (7.5, 1.5), "articulated": (7.5, 3.0)}


@pytest.fixture(scope="module", params=["rigid", "articulated"])
def seed_gait(request):
    m = ps.load_model(request.param)
    speed, sf = REFERENCE_POINT[request.param]
    g = ps.evaluate_gait(m, speed, sf, ps.default_seed(m, speed, sf), table=False)
    return m, g


def test_seed_evaluates_end_to_end(seed_gait):
    m, g = seed_gait
    assert g.complete
    assert list(g.phases) == ["1b", "2", "3", "4", "1a"]
    assert list(g.transitions) == ["1b2", "23", "34", "41a", "1a1b"]
    assert all(p.fixed_point.converged for p in g.phases.values())
    assert math.isfinite(g.cost_of_transport) and g.cost_of_transport > 0
    assert math.isfinite(g.selection_objective)
    # the seed is far from feasible (as the formulation probe found): its reasons are reported
    assert not g.feasible and g.violations
    assert all(v.where and math.isfinite(v.value) for v in g.violations)


def test_schema_and_round_trip(seed_gait, tmp_path):
    m, g = seed_gait
    path = tmp_path / "gait.json"
    g.to_json(path)
    doc = json.loads(path.read_text())
    for key in ("schema", "model", "coordinates", "joints", "speed", "stride_frequency", "stride_length", "decision",
                "feasible", "violations", "phases", "transitions", "total_work", "cost_of_transport",
                "selection_objective"):
        assert key in doc, key
    assert doc["schema"] == "pinospine.gait/1"
    assert doc["coordinates"] == list(m.coordinates) and doc["joints"] == list(m.joints)
    assert [p["label"] for p in doc["phases"]] == ["1b", "2", "3", "4", "1a"]
    assert [p["kind"] for p in doc["phases"]] == ["flight", "front_stance", "flight", "rear_stance", "flight"]
    assert [t["label"] for t in doc["transitions"]] == ["1b2", "23", "34", "41a", "1a1b"]
    assert [t["foot"] for t in doc["transitions"]] == ["front", "front", "rear", "rear", None]
    for v in doc["violations"]:
        assert set(v) >= {"name", "where", "value", "bound"}
    loaded = ps.load_gait(path)
    assert loaded.cost_of_transport == pytest.approx(g.cost_of_transport, rel=1e-15)
    np.testing.assert_array_equal(loaded.phases["2"]["qd0"], g.phases["2"].qd0)


def test_json_rechecks_with_independent_integrator(seed_gait):
    """From the JSON alone: integrate every phase with scipy on the sympy equations of motion,
    rebuild every transition's jump from its impulses, recompute the work and the CoT."""
    _, g = seed_gait
    recheck(json.loads(g.to_json()))


def test_bookkeeping_laws(seed_gait):
    m, g = seed_gait
    durations = [p.duration for p in g.phases.values()]
    assert all(d > 0 for d in durations)
    assert sum(durations) == pytest.approx(1.0 / g.stride_frequency, abs=1e-12)
    start, end = g.phases["1b"].q0, g.phases["1a"].q1
    assert end[0] - start[0] == pytest.approx(g.stride_length, abs=1e-9)
    np.testing.assert_allclose(end[1:], start[1:], atol=1e-9)
    # kinetic energy closes over the cycle: transitions + stances + flights sum to zero
    dke = sum(t.kinetic_energy_change for t in g.transitions.values())
    dke += sum(m.kinetic_energy(p.q1, p.qd1) - m.kinetic_energy(p.q0, p.qd0) for p in g.phases.values())
    assert abs(dke) < 1e-7
    assert m.potential_energy(end) == pytest.approx(m.potential_energy(start), abs=1e-8)
    # consecutive phases meet at their transitions
    for label, (before, after) in {"1b2": ("1b", "2"), "23": ("2", "3"), "34": ("3", "4"), "41a": ("4", "1a")}.items():
        t = g.transitions[label]
        np.testing.assert_allclose(t.q, g.phases[before].q1, atol=1e-9)
        np.testing.assert_allclose(t.q, g.phases[after].q0, atol=1e-12)
        np.testing.assert_array_equal(t.qd_before, g.phases[before].qd1)
        np.testing.assert_array_equal(t.qd_after, g.phases[after].qd0)
    # mid-flight: joint impulses only, momentum unchanged
    mid = g.transitions["1a1b"]
    assert mid.impulses.force is None and mid.impulses.ankle is None
    np.testing.assert_allclose(m.momentum(mid.q, mid.qd_after), m.momentum(mid.q, mid.qd_before), atol=1e-7)
    # the work split by impulse adds up to each jump's kinetic-energy change
    for t in g.transitions.values():
        assert sum(t.work_by_joint.values()) == pytest.approx(t.kinetic_energy_change, abs=1e-8)
        body = sum(a + b for a, b in t.energy_by_body.values())
        assert body == pytest.approx(t.kinetic_energy_change, abs=1e-9)
        # the by-body split (computed on first access) is the model's own before / after split,
        # and the jump's total equals the public kinetic energies'
        kb, ka = m.kinetic_energy_by_body(t.q, t.qd_before), m.kinetic_energy_by_body(t.q, t.qd_after)
        assert set(t.energy_by_body) == set(kb)
        for b, (tr, rot) in t.energy_by_body.items():
            assert tr == pytest.approx(ka[b][0] - kb[b][0], abs=1e-12)
            assert rot == pytest.approx(ka[b][1] - kb[b][1], abs=1e-12)
        assert t.kinetic_energy_change == pytest.approx(
            m.kinetic_energy(t.q, t.qd_after) - m.kinetic_energy(t.q, t.qd_before), abs=1e-12)
    shares = g.metrics["work_shares"]
    assert sum(shares.values()) == pytest.approx(1.0, abs=1e-12)


def test_same_input_same_result(seed_gait):
    m, g = seed_gait
    again = ps.evaluate_gait(m, g.speed, g.stride_frequency, g.decision, table=False)
    assert again.cost_of_transport == pytest.approx(g.cost_of_transport, rel=1e-9)


def test_infeasible_input_is_a_result_not_a_crash():
    m = ps.load_model("rigid")
    x = ps.default_seed(m, 7.5, 1.5, timing="mean_speed")
    x[-1] = -1.0  # front foot behind the apex: the descending flight would go backwards
    g = ps.evaluate_gait(m, 7.5, 1.5, x, table=False, timing="mean_speed")
    assert not g.complete and not g.feasible
    assert any(v.name == "duration" and v.where == "1b" for v in g.violations)
    assert g.violation_measure > 0
    json.loads(g.to_json())  # still serialisable


def test_bad_decision_vectors():
    m = ps.load_model("rigid")
    with pytest.raises(ps.PinospineError, match="x must have 29 .* free timing"):
        ps.evaluate_gait(m, 7.5, 1.5, np.zeros(5))
    with pytest.raises(ps.PinospineError, match="x must have 26 .* mean_speed timing"):
        ps.evaluate_gait(m, 7.5, 1.5, ps.default_seed(m), timing="mean_speed")
    x = ps.default_seed(m)
    x[-1] = -1.0  # the extended flight's forward speed
    with pytest.raises(ps.PinospineError, match="timing.v_extended must be positive"):
        ps.evaluate_gait(m, 7.5, 1.5, x)
    x = ps.default_seed(m)
    x[3] = np.nan
    with pytest.raises(ps.PinospineError, match="finite"):
        ps.evaluate_gait(m, 7.5, 1.5, x)
    with pytest.raises(ps.PinospineError, match="speed"):
        ps.evaluate_gait(m, -1.0, 1.5, ps.default_seed(m))
    with pytest.raises(ps.PinospineError, match="active torque"):
        ps.evaluate_gait(m, 7.5, 1.5, ps.default_seed(m), active_torques={"hip_rear": 80.0})


def test_decision_names():
    assert len(ps.decision_names(ps.load_model("rigid"), timing="mean_speed")) == 26
    names = ps.decision_names(ps.load_model("articulated"), with_torques=True, timing="mean_speed")
    assert len(names) == 33 and names[0] == "1b.theta1" and names[30] == "foot_front"
    names = ps.decision_names(ps.load_model("articulated"), with_torques=True)  # free timing: the default
    assert len(names) == 36 and names[31:34] == ("timing.T2", "timing.T4", "timing.v_extended")
    assert names[34:] == ("torque.hip_rear", "torque.hip_front")


def test_energy_profile(seed_gait):
    m, g = seed_gait
    e = g.energy_profile()
    assert len(e["t"]) == len(e["kinetic"]) == len(e["phase"])
    # ballistic flights conserve energy
    for label in ("1b", "3", "1a"):
        tot = e["total"][e["phase"] == label]
        assert np.ptp(tot) < 1e-6
    # the stride's energy closes: the end of 1a plus the mid-flight jump is the start of 1b
    assert e["total"][-1] + g.transitions["1a1b"].kinetic_energy_change == pytest.approx(e["total"][0], abs=1e-6)


def test_bad_budgets_seeds_grids_and_durations_have_defined_answers():
    m = ps.load_model("rigid")
    with pytest.raises(ps.PinospineError, match="budget"):
        ps.search_gait(m, 7.5, 1.5, budget=0, progress=False)
    with pytest.raises(ps.PinospineError, match="rng"):
        ps.search_gait(m, 7.5, 1.5, budget=4, rng=-1, progress=False)
    with pytest.warns(UserWarning, match="far outside"):
        ps.search_gait(m, 30.0, 1.5, budget=4, progress=False, formulation=LEGACY)
    with pytest.raises(ps.PinospineError, match="more than 1000"):
        ps.sweep(["rigid"], speeds=[6.0 + 0.001 * i for i in range(1001)], stride_frequencies=[1.5], budget=4)
    with pytest.raises(ps.PinospineError, match="integration steps"):
        ps.simulate_phase(m, "flight", np.r_[0.0, 1.0, np.zeros(5)], np.zeros(7), 1e4)
    x = ps.default_seed(m, 7.5, 1.5, timing="mean_speed")
    x[-1] = 30.0  # a front foot 30 m ahead: a descending flight of seconds
    g = ps.evaluate_gait(m, 7.5, 1.5, x, table=False, timing="mean_speed")
    assert not g.complete and any(v.name == "duration_limit" for v in g.violations)
