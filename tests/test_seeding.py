"""Constructive seeds (pinospine.seeding): stance subproblems, determinism, full runs (slow)."""

import numpy as np
import pytest

import pinospine as ps
from pinospine.decision import decision_names
from pinospine.formulation import LEGACY
from pinospine.seeding import (
    constructive_seed,
    plausibility,
    simulate_stance,
    solve_stance,
    stance_angles,
    stance_penalty,
)


def test_stance_angles_torque_sign_follows_the_knee():
    m = ps.load_model("rigid")
    z = np.array([0, 0, 20, 0, -50, -50, -45, -30, -45, -30, 55.0])
    a, b, g = stance_angles(m, "front", z)
    assert g == pytest.approx(55.0)  # knee behind -> G > 0
    z[4:6] *= -1
    assert stance_angles(m, "front", z)[2] == pytest.approx(-55.0)
    z[-1] = 90.0
    assert abs(stance_angles(m, "front", z)[2]) == pytest.approx(60.0)
    co = list(m.coordinates[2:])
    # lower-leg absolute angle = thesis alpha4 + torso pitch
    assert np.rad2deg(a[co.index("alpha4")] + a[0]) == pytest.approx(20.0)


def test_front_stance_subproblem_converges_to_a_compressive_stance():
    m = ps.load_model("rigid")
    st = solve_stance(m, "front", 7.5, rng=0, budget=2000)
    assert st.penalty == 0.0
    assert st.torque > 0.0  # knee-back leg, positive hip torque (FINDINGS insight a)
    s = simulate_stance(m, "front", st.start, st.end, st.torque, 7.5)
    assert stance_penalty(s, 7.5) == 0.0
    assert s["fz"].min() >= 60.0 - 1e-9
    assert abs(s["v0"][0] - 7.5) <= 0.4 and abs(s["v1"][0] - 7.5) <= 0.4
    assert st.info["duration"] >= 0.02


def test_constructive_seed_is_deterministic_with_a_tiny_budget():
    a = constructive_seed("rigid", 7.5, 1.5, rng=3, budget=20)
    b = constructive_seed("rigid", 7.5, 1.5, rng=3, budget=20)
    m = ps.load_model("rigid")
    assert a.x.shape == (len(decision_names(m, with_torques=True, timing="mean_speed")),)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.evaluations == b.evaluations
    assert [s["name"] for s in a.stages][:3] == ["stance_front", "stance_rear", "assembly"]
    # the reported gait is a fresh evaluation of x
    fresh = ps.evaluate_gait(m, 7.5, 1.5, a.x, table=False, timing="mean_speed")  # the seed's layout
    assert fresh.violation_measure == pytest.approx(a.gait.violation_measure)
    assert a.feasible == fresh.feasible


def test_plausibility_is_zero_for_the_builtin_seed_and_grows_with_a_bent_spine():
    m = ps.load_model("articulated")
    x = ps.default_seed(m)
    assert plausibility(m, x) == 0.0
    x[1] += np.deg2rad(60.0)  # apex theta2: spine bent 60 deg, front torso pitched 60 deg
    assert plausibility(m, x) == pytest.approx((15.0 + 25.0) / 10.0)


@pytest.mark.slow
@pytest.mark.parametrize("kind, sf", [("rigid", 1.5), ("articulated", 3.0)])
def test_constructive_seed_reference_points_are_feasible(kind, sf):
    r = constructive_seed(kind, 7.5, sf, rng=0, formulation=LEGACY)
    assert r.feasible
    g = ps.evaluate_gait(kind, 7.5, sf, r.x, table=False, formulation=LEGACY)
    assert g.feasible
    assert plausibility(ps.load_model(kind), g.decision) == 0.0
