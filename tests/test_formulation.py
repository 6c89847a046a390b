"""The formulation options: their values, where they are recorded, and the physics each one
changes (checked against an independent law, not against the code's own output)."""

from __future__ import annotations

import json
import math
import sqlite3

import numpy as np
import pytest

import pinospine as ps
from pinospine.formulation import DEFAULT, KEYS, LEGACY, Formulation, formulation
from pinospine.models import GRAVITY, with_torque_mapping
from pinospine.store import ResultStore


def test_defaults_and_keys():
    assert DEFAULT == Formulation("free", "physical", True, None, "absolute_power_ankle")
    assert LEGACY == Formulation("mean_speed", "physical", False, None, "kinetic_energy")
    # cost is written unless it is eq. 3.11's: a formulation object without it (every document
    # and stored point made before the option, and the eq. 3.11 variants' since) means eq. 3.11
    # min_stance is written only when given: every key made before the option is unchanged
    assert KEYS == ("timing", "torque_mapping", "joint_limits", "force_limit", "cost", "min_stance")
    assert tuple(DEFAULT.to_dict()) == KEYS[:5]
    assert DEFAULT.cost == "absolute_power_ankle"
    assert DEFAULT.key() == ('{"cost":"absolute_power_ankle","force_limit":null,"joint_limits":true,"timing":"free",'
                             '"torque_mapping":"physical"}')
    # the default until 2026-12-22: its stored points and documents keep their key
    assert Formulation(cost="actuator_work").key() == (
        '{"cost":"actuator_work","force_limit":null,"joint_limits":true,"timing":"free","torque_mapping":"physical"}')
    ke = Formulation(cost="kinetic_energy")
    assert tuple(ke.to_dict()) == KEYS[:4]
    assert ke.key() == '{"force_limit":null,"joint_limits":true,"timing":"free","torque_mapping":"physical"}'
    assert formulation(ke.key()) == ke != DEFAULT and formulation(ke.to_dict()) == ke
    assert "eq. 3.11" in ke.label() and "eq. 3.11" in LEGACY.label() and "3.11" not in DEFAULT.label()
    assert formulation(DEFAULT.key()) == DEFAULT and formulation(LEGACY.to_dict()) == LEGACY
    assert formulation(None, force_limit=50) == Formulation(force_limit=50.0)
    # options given as keywords keep the other choices, the cost included
    assert formulation(ke, timing="mean_speed") == Formulation("mean_speed", cost="kinetic_energy")
    assert formulation(LEGACY, joint_limits=True).cost == "kinetic_energy"


@pytest.mark.parametrize(("kw", "names"), [
    ({"timing": "fast"}, "'free', 'mean_speed'"),
    ({"torque_mapping": "cheetah"}, "'physical', 'dissertation'"),
    ({"joint_limits": "yes"}, "True or False"),
    ({"force_limit": -5.0}, "positive number"),
    ({"cost": "metabolic"}, "'actuator_work', 'kinetic_energy'"),
    ({"min_stance": 0.0}, "min_stance must be None or a duration"),
    ({"min_stance": 2.0}, r"min_stance must be None or a duration in s in \(0, 0.5\]"),
    ({"min_stance": float("nan")}, "min_stance must be None"),
    ({"min_stance": True}, "min_stance must be None"),
])
def test_unknown_values_are_refused_naming_the_choices(kw, names):
    with pytest.raises(ValueError, match=names):
        Formulation(**kw)
    m = ps.load_model("rigid")
    with pytest.raises(ValueError, match=names):
        ps.evaluate_gait(m, 7.5, 1.5, ps.default_seed(m), **kw)
    with pytest.raises(ValueError, match="unknown keys"):
        formulation({"timing": "free", "spine": True})


def test_gait_documents_record_their_formulation():
    m = ps.load_model("rigid")
    x = ps.default_seed(m, 7.5, 1.5)
    g = ps.evaluate_gait(m, 7.5, 1.5, x, table=False, force_limit=50.0)
    d = json.loads(g.to_json(trajectories=False))
    assert d["schema"] == "pinospine.gait/1"
    assert d["formulation"] == {"timing": "free", "torque_mapping": "physical", "joint_limits": True,
                                "force_limit": 50.0, "cost": "absolute_power_ankle"}
    assert d["physical"] is True and "notice" not in d
    assert ps.load_gait(d).formulation == d["formulation"]
    assert len(d["decision"]) == len(ps.decision_names(m, timing="free"))


def test_store_keeps_variants_of_a_point_side_by_side(tmp_path):
    m = ps.load_model("rigid")
    from pinospine.store import point_row

    db = tmp_path / "v.sqlite"
    with ResultStore(db) as store:
        for form in (DEFAULT, LEGACY, Formulation(torque_mapping="dissertation")):
            x = ps.default_seed(m, 7.5, 1.5, timing=form.timing)
            g = ps.evaluate_gait(m, 7.5, 1.5, x, table=False, formulation=form)
            common = dict(budget="quick", rng=0, seed_origin="builtin", evaluations=1, wall_time=0.0)
            assert store.put_point([point_row(g, "selection", **common), point_row(g, "optimisation", **common)]) == 2
        assert len(store.points()) == 6
        assert store.has("rigid", 7.5, 1.5) and store.has("rigid", 7.5, 1.5, formulation=LEGACY)
        assert not store.has("rigid", 7.5, 1.5, formulation=Formulation(force_limit=50))
        assert set(store.formulations()) == {DEFAULT, LEGACY, Formulation(torque_mapping="dissertation")}
        physical = {r["formulation"]: r["physical"] for r in store.points()}
        assert physical[Formulation(torque_mapping="dissertation").key()] == 0
        assert physical[DEFAULT.key()] == 1


def _schema1(path):
    """A results database as schema 1 wrote it (no formulation column)."""
    with sqlite3.connect(path) as c:
        c.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT)")
        c.execute("INSERT INTO meta VALUES ('schema_version', '1'), ('application', 'pinospine')")
        c.execute("CREATE TABLE points (id INTEGER PRIMARY KEY, model TEXT NOT NULL, speed REAL NOT NULL, "
                  "stride_frequency REAL NOT NULL, stage TEXT NOT NULL, feasible INTEGER NOT NULL, "
                  "complete INTEGER NOT NULL, cost_of_transport REAL, gait TEXT NOT NULL, "
                  "UNIQUE (model, speed, stride_frequency, stage))")
        for stage in ("selection", "optimisation"):
            c.execute("INSERT INTO points (model, speed, stride_frequency, stage, feasible, complete, "
                      "cost_of_transport, gait) VALUES ('rigid', 7.5, 1.5, ?, 1, 1, 0.15, '{}')", (stage,))


def test_a_schema_1_database_opens_read_only_and_migrates_on_write(tmp_path):
    db = tmp_path / "old.sqlite"
    _schema1(db)
    with ResultStore(db, readonly=True) as store:  # read as if migrated, the file untouched
        rows = store.points()
        assert len(rows) == 2 and {r["formulation"] for r in rows} == {LEGACY.key()}
        assert store.has("rigid", 7.5, 1.5, formulation=LEGACY) and not store.has("rigid", 7.5, 1.5)
    with sqlite3.connect(db) as c:
        assert c.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()[0] == "1"
    with ResultStore(db) as store:  # written to: migrated, rows kept under LEGACY
        assert store.get("rigid", 7.5, 1.5, formulation=LEGACY).cost_of_transport == 0.15
        assert len(store.points(formulation=LEGACY)) == 2
    with sqlite3.connect(db) as c:
        assert c.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()[0] == "2"


def _foot_angular_momentum(m, q, qd, foot_xz):
    """Angular momentum about a ground point (kg*m^2/s, counter-clockwise), from the centroidal
    momentum: L_G + (r_G - r_foot) x p."""
    px, pz, lg = m.momentum(q, qd)
    cx, cz = m.com(q)
    dx, dz = cx - foot_xz[0], cz - foot_xz[1]
    return lg + dx * pz - dz * px


@pytest.mark.parametrize("kind", ["rigid", "articulated"])
@pytest.mark.parametrize("foot", ["rear", "front"])
def test_dissertation_mapping_is_an_external_moment_on_the_torso(kind, foot):
    """Over a stance the angular momentum about the pinned foot changes by the moment of gravity
    integrated over time (the ankle is passive) -- and, with the dissertation's mapping, by
    -G T more: its hip torque acts as an external moment on the torso (the law of angular
    momentum about a fixed point; the dynamics are Pinocchio's)."""
    m = ps.load_model(kind)
    md = with_torque_mapping(m, "dissertation")
    assert md.torque_mapping == "dissertation" and md.physical_model is m
    assert ps.load_model(kind, torque_mapping="dissertation") is md
    sf = 1.5 if kind == "rigid" else 3.0
    g = ps.evaluate_gait(m, 7.5, sf, ps.default_seed(m, 7.5, sf), table=False)
    label = "2" if foot == "front" else "4"
    p = g.phases[label]
    joint = "hip_front" if foot == "front" else "hip_rear"
    torque = 40.0
    out = {}
    for model in (m, md):
        tr = ps.simulate_phase(model, f"{foot}_stance", p.q0, p.qd0, p.duration, {joint: torque},
                               samples_per_step=8, max_step=1e-3)
        foot_xz = m.feet(p.q0)[foot]
        L = np.array([_foot_angular_momentum(m, q, qd, foot_xz) for q, qd in zip(tr.q, tr.qd, strict=True)])
        moment = np.array([-m.total_mass * GRAVITY * (m.com(q)[0] - foot_xz[0]) for q in tr.q])
        integral = float(np.sum(0.5 * (moment[1:] + moment[:-1]) * np.diff(tr.t)))
        out[model.torque_mapping] = L[-1] - L[0] - integral
    assert abs(out["physical"]) < 1e-5
    assert out["dissertation"] == pytest.approx(-torque * p.duration, rel=1e-4)


def test_dissertation_mapping_changes_stance_transition_impulses_only():
    """The stance transitions' joint columns carry -1 on the torso angle for the hips; the
    mid-flight ones are physical (joint impulses there cannot change the angular momentum)."""
    m = ps.load_model("articulated")
    md = with_torque_mapping(m, "dissertation")
    q = np.zeros(m.n)
    q[1] = 0.6
    cols_p, cols_d = m.impulse_columns(q, "rear"), md.impulse_columns(q, "rear")
    diff = cols_d - cols_p
    j_r, j_f = m.joints.index("hip_rear"), m.joints.index("hip_front")
    th1, th2 = m.coordinates.index("theta1"), m.coordinates.index("theta2")
    expected = np.zeros_like(diff)
    expected[th1, j_r] = expected[th2, j_f] = -1.0
    np.testing.assert_array_equal(diff, expected)
    np.testing.assert_array_equal(md.impulse_columns(q), m.impulse_columns(q))  # mid-flight: physical


def test_free_timing_keeps_the_period_and_stride_exact():
    """Free timing changes the durations and the phases' forward speeds, never the period or the
    stride length; the extended flight moves at the decision's speed in both halves."""
    m = ps.load_model("rigid")
    x = ps.default_seed(m, 7.5, 1.5)
    names = ps.decision_names(m)
    x[names.index("timing.T2")] *= 1.3
    x[names.index("timing.T4")] *= 0.8
    x[names.index("timing.v_extended")] = 7.9
    g = ps.evaluate_gait(m, 7.5, 1.5, x, table=False, joint_limits=False)
    assert g.complete
    d = g.metrics["durations"]
    assert sum(d.values()) == pytest.approx(1 / 1.5, rel=1e-12)
    assert d["2"] == pytest.approx(x[names.index("timing.T2")]) and d["4"] == pytest.approx(x[names.index("timing.T4")])
    # the centre of mass: apex at x = 0, next apex at x = SL, forward speed 7.9 in both halves of 1b/1a
    for label in ("1b", "1a"):
        ph = g.phases[label]
        c0, c1 = m.com(ph.q0)[0], m.com(ph.q1)[0]
        assert (c1 - c0) / ph.duration == pytest.approx(7.9, rel=1e-9)
        assert m.momentum(ph.q0, ph.qd0)[0] / m.total_mass == pytest.approx(7.9, rel=1e-9)
    assert m.com(g.phases["1a"].q1)[0] - m.com(g.phases["1b"].q0)[0] == pytest.approx(7.5 / 1.5, rel=1e-12)
    speeds = g.metrics["phase_speeds"]
    travel = sum(speeds[lab] * d[lab] for lab in d)
    assert travel == pytest.approx(7.5 / 1.5, rel=1e-9)
    assert math.isfinite(g.cost_of_transport)


def test_a_dissertation_mapping_gait_rechecks_independently():
    """The sympy/Lagrange reference with DgsT's extra term written in (tests/recheck.py)
    reproduces a gait evaluated under the dissertation's mapping: stances, impulses, work."""
    from recheck import recheck

    m = ps.load_model("rigid")
    x = ps.default_seed(m, 7.5, 1.5, timing="mean_speed", anatomical_knees=False)
    g = ps.evaluate_gait(m, 7.5, 1.5, x, table=False, formulation=LEGACY, torque_mapping="dissertation",
                         samples_per_step=1)
    assert g.complete
    recheck(json.loads(g.to_json()))


def test_seeds_from_another_point_get_this_points_timing():
    """A free-timing seed found at 7.5 m/s carries its timing to 6 m/s scaled (durations x
    7.5/6, extended-flight speed x 6/7.5) and, as another candidate, the mean-speed timing of
    its own waypoints at 6 m/s; a seed whose stance would run backwards is dropped."""
    from pinospine.decision import mean_speed_timing, timed_candidates

    m = ps.load_model("rigid")
    x = ps.default_seed(m, 7.5, 1.5)
    names = ps.decision_names(m)
    i = names.index("timing.T2")
    # the mean-speed timing, carried and scaled, is the mean-speed timing of the new point
    assert len(timed_candidates(m, 6.0, 1.5, x, "free", at=(7.5, 1.5))) == 1
    x[i], x[i + 2] = 1.2 * x[i], 7.9  # a timing of its own
    cands = timed_candidates(m, 6.0, 1.5, x, "free", at=(7.5, 1.5))
    assert len(cands) == 2
    np.testing.assert_allclose(cands[0][i:i + 3], mean_speed_timing(m, 6.0, 1.5, x))
    np.testing.assert_allclose(cands[1][i:i + 3], [x[i] * 7.5 / 6.0, x[i + 1] * 7.5 / 6.0, 7.9 * 6.0 / 7.5],
                               rtol=1e-12)
    np.testing.assert_array_equal(cands[1][:i], x[:i])  # the waypoints and the foot plant are the seed's
    # front stance waypoints swapped: its centre of mass would move backwards at the mean speed
    k = m.n - 2
    back = x.copy()
    back[k:2 * k], back[2 * k:3 * k] = x[2 * k:3 * k], x[k:2 * k]
    assert mean_speed_timing(m, 6.0, 1.5, back)[0] < 0
    cands = timed_candidates(m, 6.0, 1.5, back, "free", at=(7.5, 1.5))
    assert len(cands) == 1 and cands[0][i] > 0  # only the carried timing is left


def test_a_stance_that_runs_backwards_under_free_timing_is_infeasible():
    m = ps.load_model("rigid")
    x = ps.default_seed(m, 7.5, 1.5)
    names = ps.decision_names(m)
    x[names.index("timing.T2")] = 0.2
    x[names.index("timing.T4")] = 0.2  # the gathered flight gets what is left of the period
    g = ps.evaluate_gait(m, 7.5, 1.5, x, table=False)
    assert any(v.name in ("duration", "forward_travel") for v in g.violations)


def test_the_cost_option_changes_the_cost_of_transport_and_nothing_else():
    """The same stride under both costs: identical states, checks and metrics but the CoT,
    which divides eq. 3.11's kinetic-energy changes or every actuator's absolute work by
    m g SL; the actuator work re-checks independently (tests/recheck.py: each joint impulse's
    work from the reference equations, each stance hip torque's |power| integrated on a fine
    grid)."""
    from recheck import recheck

    r = ps.search_gait("rigid", 7.5, 1.5, budget=60, rng=0, progress=False, refine=False)
    x = r.x
    a = ps.evaluate_gait("rigid", 7.5, 1.5, x, table=False, samples_per_step=4, cost="kinetic_energy")
    b = ps.evaluate_gait("rigid", 7.5, 1.5, x, table=False, samples_per_step=4, cost="actuator_work")
    assert b.formulation == Formulation(cost="actuator_work")
    assert a.complete and b.complete
    assert [(v.name, v.where, v.value) for v in a.violations] == [(v.name, v.where, v.value) for v in b.violations]
    for lab in a.phases:
        np.testing.assert_array_equal(a.phases[lab].qd0, b.phases[lab].qd0)
    weight_sl = a.metrics["period"] * 0 + 24.0 * GRAVITY * a.stride_length
    assert a.total_work == a.metrics["kinetic_energy_work"] == b.metrics["kinetic_energy_work"]
    assert b.total_work == b.metrics["actuator_work"] == a.metrics["actuator_work"]
    assert b.cost_of_transport == pytest.approx(b.metrics["actuator_work"] / weight_sl, rel=1e-12)
    # an actuator's absolute work bounds the net kinetic-energy change it makes, joint by joint
    assert b.metrics["actuator_work"] >= a.metrics["kinetic_energy_work"] - sum(
        abs(t.work_by_joint.get("foot_force", 0.0)) + abs(t.work_by_joint.get("ankle", 0.0))
        for t in a.transitions.values()) - 1e-9
    out = recheck(json.loads(b.to_json()))
    assert out["cost_of_transport"] == pytest.approx(b.cost_of_transport, rel=1e-4)
    recheck(json.loads(a.to_json()))


def test_min_stance_adds_its_check_and_changes_nothing_else():
    """The shortest-stance option: the same stride evaluated with and without it has the same
    states, checks, metrics and cost; it adds one ``stance_duration`` check per stance (a
    violation where the stance is shorter), whose gradient is the stance duration's; its key
    and document record it and read back."""
    m = ps.load_model("rigid")
    x = ps.default_seed(m, 7.5, 1.5)
    names = ps.decision_names(m)
    x[names.index("timing.T2")] = 0.012  # a 12 ms front stance
    a = ps.evaluate_gait(m, 7.5, 1.5, x, table=False)
    b = ps.evaluate_gait(m, 7.5, 1.5, x, table=False, min_stance=0.02, gradients=True)
    assert a.complete and b.complete
    assert a.cost_of_transport == b.cost_of_transport and a.metrics["durations"] == b.metrics["durations"]
    extra = [c for c in b.constraint_values if c.name == "stance_duration"]
    assert [(c.where, c.side, c.bound) for c in extra] == [("2", "lower", 0.02), ("4", "lower", 0.02)]
    assert [c for c in b.constraint_values if c.name != "stance_duration"] == list(a.constraint_values)
    assert extra[0].value == pytest.approx(0.012)
    assert extra[1].value == pytest.approx(b.metrics["durations"]["4"])
    new = [v for v in b.violations if v not in a.violations]
    assert [(v.name, v.where) for v in new] == [("stance_duration", "2")] + (
        [("stance_duration", "4")] if b.metrics["durations"]["4"] < 0.02 else [])
    assert not b.feasible
    np.testing.assert_array_equal(b.gradients["stance_duration@2"], b.gradients["duration@2"])
    assert np.count_nonzero(b.gradients["stance_duration@2"]) >= 1
    form = Formulation(min_stance=0.02)
    assert b.formulation == form and "stances >= 20 ms" in form.label()
    assert json.loads(form.key())["min_stance"] == 0.02 and formulation(form.key()) == form
    d = json.loads(b.to_json(trajectories=False))
    assert d["formulation"]["min_stance"] == 0.02
    assert ps.load_gait(d).formulation == d["formulation"]
    again = ps.reevaluate(d)
    assert [(v.name, v.where) for v in again.violations if v.name == "stance_duration"] == [
        (v.name, v.where) for v in b.violations if v.name == "stance_duration"]


def test_min_stance_seeds_get_long_enough_stances_and_the_sweep_stores_the_option(tmp_path):
    """A free-timing search under min_stance also starts from each candidate with its stances
    raised to the bound (the timing bounds are relative to the start), and a sweep given the
    keyword stores its points under that formulation."""
    from pinospine.decision import decision_size, default_torques
    from pinospine.search import _seeds

    m = ps.load_model("rigid")
    i = decision_size(m)
    form = Formulation(min_stance=0.05)
    seeds = _seeds(m, 7.0, 5.1, [("neighbour@7,4.8", ps.default_seed(m, 7.0, 4.8))], default_torques(m),
                   decision_size(m, timing="free"), form)
    plain = [(o, x) for o, x in seeds if "+stance" not in o]
    raised = [(o, x) for o, x in seeds if "+stance" in o]
    assert len(raised) == sum(1 for _, x in plain if min(x[i], x[i + 1]) < 0.05) > 0
    assert ("neighbour+stance@7,4.8" in [o for o, _ in raised])
    for _, x in raised:
        assert min(x[i], x[i + 1]) >= 0.05
    assert not any("+stance" in o for o, _ in _seeds(m, 7.0, 5.1, None, default_torques(m),
                                                       decision_size(m, timing="free"), DEFAULT))
    db = tmp_path / "r.sqlite"
    ps.sweep(["rigid"], [7.5], [1.5], budget=4, db=db, workers=1, progress=False, refine=False, min_stance=0.02)
    with ResultStore(db) as store:
        assert store.has("rigid", 7.5, 1.5, formulation=Formulation(min_stance=0.02))
        assert not store.has("rigid", 7.5, 1.5, formulation=DEFAULT)
