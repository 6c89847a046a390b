"""The constraint table: one declaration read by the checks, the violation measure, the
selection objective and the documentation."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pinospine as ps
from pinospine.constraints import CONSTRAINTS, FRICTION, IMPULSE_LIMIT, excess

ROOT = Path(__file__).resolve().parents[1]


def test_docs_tables_are_generated_from_the_package():
    out = subprocess.run([sys.executable, str(ROOT / "tools" / "docs_tables.py"), "--check"], capture_output=True,
                         text=True, cwd=ROOT)
    assert out.returncode == 0, out.stdout + out.stderr


@pytest.mark.parametrize("name", list(CONSTRAINTS))
def test_excess_grows_past_the_bound_on_the_declared_side(name):
    c = CONSTRAINTS[name]
    bound = 1.0 if c.bound is None else c.bound
    scale = c.scale_at(bound)  # a relative scale (None) is the bound's
    outward = -1.0 if c.side == "lower" else 1.0
    if name == "fixed_point":  # a log measure: a failed solve ranks behind every converged one
        assert excess(name, 1e-6, bound) > 10.0
        assert excess(name, 1e-3, bound) > excess(name, 1e-6, bound)
        return
    if c.side == "range":  # reported against the limit passed, from either side
        assert excess(name, bound + c.scale, bound) == pytest.approx(1.0)
        assert excess(name, bound - 2 * c.scale, bound) == pytest.approx(2.0)
        assert excess(name, math.nan, bound) == 30.0
        return
    assert excess(name, bound - outward * scale, bound) == 0.0
    assert excess(name, bound + outward * scale, bound) == pytest.approx(1.0)
    assert excess(name, math.nan, bound) == 30.0
    assert c.violated(bound + outward * (c.tolerance + 1e-3 * scale), bound)
    assert not c.violated(bound + outward * 0.5 * c.tolerance, bound)
    assert c.violated(math.nan, bound)


def test_every_reported_violation_is_a_declared_constraint():
    names = set()
    for kind, sf in (("rigid", 1.5), ("articulated", 3.0)):
        m = ps.load_model(kind)
        x0 = ps.default_seed(m, 7.5, sf)
        gen = np.random.default_rng(3)
        for _ in range(6):
            g = ps.evaluate_gait(m, 7.5, sf, x0 + gen.normal(0, 0.05, len(x0)) * (np.arange(len(x0)) < len(x0) - 3),
                                 table=False, force_limit=10.0, closure="constraint")
            names |= {v.name for v in g.violations}
            for v in g.violations:
                c = CONSTRAINTS[v.name]
                if c.bound is not None and v.name != "fixed_point":
                    assert v.bound == c.bound
    assert names <= set(CONSTRAINTS)
    assert len(names) >= 4  # the probe did reach several constraints
    assert "joint_range" in names  # the built-in seed's random neighbours pass some anatomical range


def test_joint_ranges_follow_the_declared_quantities():
    """Each range is checked on the quantity it names, from either side, and reports the sample
    furthest outside against the limit it passes (an independent computation from the angles)."""
    from pinospine.constraints import JOINT_RANGES, joint_range_violations

    m = ps.load_model("articulated")
    co = m.coordinates
    rng = {r.quantity: (math.radians(r.low), math.radians(r.high)) for r in JOINT_RANGES}
    q = np.zeros((3, m.n))
    q[:, co.index("alpha1")] = [-0.3, -0.4, -0.5]  # knee_rear = alpha1 - alpha2 < 0: stifle forward
    q[:, co.index("alpha4")] = [0.3, 0.2, 0.1]  # knee_front > 0: elbow back
    assert joint_range_violations(co, "2", q) == []
    bad = q.copy()
    bad[1, co.index("alpha1")] = 0.2  # the rear knee bent backwards at one sample
    bad[2, co.index("theta2")] = math.radians(35.0)  # front torso half pitched up: pitch and spine bend
    out = {w: (v, b) for w, v, b in joint_range_violations(co, "2", bad)}
    assert out["2:knee_rear"] == (pytest.approx(0.2), rng["knee_rear"][1])
    assert out["2:pitch:theta2"] == (pytest.approx(math.radians(35.0)), rng["pitch"][1])
    assert "2:spine" not in out  # 35 deg of bend is inside +-40
    bad[0, co.index("alpha2")] = -2.0  # hind thigh far back: below the hip range
    out = {w: (v, b) for w, v, b in joint_range_violations(co, "2", bad)}
    assert out["2:hip_rear"] == (pytest.approx(-2.0), rng["hip_rear"][0])


def test_options_change_what_they_claim_and_nothing_else():
    """Free timing with the mean-speed values is the mean-speed stride; joint ranges only add
    joint_range violations; the force limit only adds impulse_magnitude; the dissertation's
    torque mapping changes the stances and stance transitions but not the geometry."""
    from pinospine.formulation import LEGACY

    for kind, sf in (("rigid", 1.5), ("articulated", 3.0)):
        m = ps.load_model(kind)
        x = ps.default_seed(m, 7.5, sf, timing="mean_speed", anatomical_knees=False)
        base = ps.evaluate_gait(m, 7.5, sf, x, table=False, formulation=LEGACY)
        free = ps.evaluate_gait(m, 7.5, sf, ps.default_seed(m, 7.5, sf, anatomical_knees=False), table=False,
                                formulation=LEGACY, timing="free")
        assert free.cost_of_transport == pytest.approx(base.cost_of_transport, rel=1e-10)
        for lab in base.phases:
            assert free.metrics["durations"][lab] == pytest.approx(base.metrics["durations"][lab], rel=1e-12)
        limited = ps.evaluate_gait(m, 7.5, sf, x, table=False, formulation=LEGACY, joint_limits=True)
        assert limited.cost_of_transport == base.cost_of_transport
        extra = [v for v in limited.violations if v not in base.violations]
        assert extra and {v.name for v in extra} == {"joint_range"}
        forced = ps.evaluate_gait(m, 7.5, sf, x, table=False, formulation=LEGACY, force_limit=1.0)
        assert {v.name for v in forced.violations if v not in base.violations} == {"impulse_magnitude"}
        diss = ps.evaluate_gait(m, 7.5, sf, x, table=False, formulation=LEGACY, torque_mapping="dissertation")
        assert diss.metrics["durations"] == base.metrics["durations"]
        assert not diss.to_dict()["physical"] and "NON-PHYSICAL" in diss.to_dict()["notice"]
        assert diss.phases["3"].qd0 is not None
        # flights are torque-free: the gathered flight's fixed point is the same under both mappings
        np.testing.assert_allclose(diss.phases["3"].qd0, base.phases["3"].qd0, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(diss.phases["2"].q1, base.phases["2"].q1, atol=1e-9)  # same waypoints
        assert not np.allclose(diss.phases["2"].qd0, base.phases["2"].qd0)  # different stance dynamics


def test_selection_objective_steps_at_the_declared_bounds():
    from pinospine.energetics import selection_objective
    from pinospine.models import TransitionImpulses
    from pinospine.records import TransitionResult

    def sm(ix, iz):
        imp = TransitionImpulses({}, np.array([ix, iz]), 0.0, np.zeros(3))
        t = TransitionResult("1b2", "front", None, None, None, imp, 0.0, {}, {})
        return selection_objective({"1b2": t}, {}, {})

    below, above = IMPULSE_LIMIT * (1 - 1e-9), IMPULSE_LIMIT * (1 + 1e-9)
    assert sm(0.0, above) / sm(0.0, below) == pytest.approx(5.0, rel=1e-6)  # c1: 0.1 -> 0.5
    iz = 10.0
    jump = sm(iz * FRICTION * (1 + 1e-9), iz) - sm(iz * FRICTION * (1 - 1e-9), iz)
    assert jump == pytest.approx((500.0 - 0.1) * FRICTION, rel=1e-3)  # c2: 0.1 -> 500


def test_physical_limits_scale_by_dynamic_similarity():
    """The size-dependent bounds: the dissertation's for the built-in models; for a body mu
    times as heavy and lambda times as long, torque ~ M g L, linear impulse ~ M sqrt(g L),
    angular impulse ~ M L sqrt(g L), speed ~ sqrt(g L) -- checked here against the dimensions
    (a scaled copy of the dissertation's dog at equal Froude number), and the relative scale
    of the checks against them follows the bound."""
    from pinospine.constraints import physical_limits, scaled_limits
    from pinospine.decision import TORQUE_LIMIT

    d = physical_limits(ps.load_model("rigid"))
    assert (d.torque, d.ankle_impulse, d.touchdown_foot_speed, d.impulse) == (TORQUE_LIMIT, 2.0, 0.5, 50.0)
    assert physical_limits(ps.load_model("articulated")) == d
    mu, lam = 0.25, 0.5
    s = scaled_limits(mu, lam)
    g = 9.81
    # each bound over its dimensional unit at the model's scale is the same number as the dog's
    m0, l0 = 24.0, 0.6
    for big, small, unit0, unit in (
            (d.torque, s.torque, m0 * g * l0, mu * m0 * g * lam * l0),
            (d.impulse, s.impulse, m0 * math.sqrt(g * l0), mu * m0 * math.sqrt(g * lam * l0)),
            (d.ankle_impulse, s.ankle_impulse, m0 * l0 * math.sqrt(g * l0),
             mu * m0 * lam * l0 * math.sqrt(g * lam * l0)),
            (d.touchdown_foot_speed, s.touchdown_foot_speed, math.sqrt(g * l0), math.sqrt(g * lam * l0))):
        assert small / unit == pytest.approx(big / unit0, rel=1e-12)
    assert scaled_limits(1.0, 1.0) == d
    ankle = CONSTRAINTS["ankle_impulse"]
    assert excess("ankle_impulse", 2 * s.ankle_impulse, s.ankle_impulse) == pytest.approx(1.0)
    assert ankle.violated(1.01 * s.ankle_impulse, s.ankle_impulse) and not ankle.violated(s.ankle_impulse,
                                                                                          s.ankle_impulse)


def test_swing_foot_clearance_leaves_out_the_instants_a_foot_is_on_the_ground_by_construction(kernel):
    """The touching-down foot's last sample and the lifting-off foot's first sample are on the
    ground whatever the stride: the check is over the other samples (a check that is 0 at every
    stride would sit on its bound, and the refinement could not keep a margin to it)."""
    import pinospine as ps
    from pinospine.cycle import LIFTED_OFF, TOUCHING_DOWN

    assert LIFTED_OFF == {"3": "front", "1a": "rear"} and TOUCHING_DOWN == {"1b": "front", "3": "rear"}
    m = ps.load_model("rigid")
    g = ps.evaluate_gait(m, 7.5, 1.5, ps.default_seed(m, 7.5, 1.5), table=False, samples_per_step=1)
    values = {c.where: c.value for c in g.constraint_values if c.name == "swing_foot_clearance"}
    for label, foot in LIFTED_OFF.items():
        z = g.phases[label].trajectory.feet[foot][:, 1]
        assert abs(z[0]) < 1e-9  # on the ground at lift-off
        assert values[f"{label}:{foot}"] == pytest.approx(z[1:].min(), abs=1e-15)
        assert values[f"{label}:{foot}"] > 1e-6  # the seed's foot rises
