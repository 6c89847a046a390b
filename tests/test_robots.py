"""Planar virtual-leg models derived from example-robot-data's quadrupeds (docs/robots.md): the
derived models keep the source's total mass, leg lengths and whole-body pitch inertia (read
here from the source URDF with Pinocchio directly), run through the whole pipeline, and scale
their speeds and stride frequencies by Froude number; the built-in models are unchanged."""

from __future__ import annotations

import importlib
import json
import math

import numpy as np
import pinocchio as pin
import pytest

import pinospine as ps
import pinospine.formulation
from pinospine import decision, robots
from pinospine.cli import main

sweep_module = importlib.import_module("pinospine.sweep")
SHIPPED = [r for r, path in robots.available().items() if path is not None]
REQUIRED = ("solo12", "a1", "anymal_b", "anymal_c")  # and go1 or go2: the issue's robots


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    """derive_model's default folder is the user cache: a fresh one per test."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))


def _source(robot):
    """The source model (fixed base, nominal pose) and, per leg, its hip and knee joints (the foot
    frame's joint and that joint's parent) and foot frame, read with Pinocchio directly."""
    pm = pin.buildModelFromUrdf(str(robots.source_urdf(robot)))
    data = pm.createData()
    pin.forwardKinematics(pm, data, pin.neutral(pm))
    pin.updateFramePlacements(pm, data)
    legs = [(pm.parents[f.parentJoint], f.parentJoint, i) for i, f in enumerate(pm.frames)
            if f.type == pin.FrameType.BODY and f.name.lower().endswith("foot")]
    return pm, data, legs


def _pitch_inertia(bodies) -> float:
    """Whole-body pitch inertia about the centre of mass of ``[(mass, com xyz, I 3x3 world)]``."""
    m = sum(b[0] for b in bodies)
    c = sum(b[0] * b[1] for b in bodies) / m
    return sum(b[2][1, 1] + b[0] * ((b[1][0] - c[0]) ** 2 + (b[1][2] - c[2]) ** 2) for b in bodies)


def test_the_wheel_ships_the_issues_robots():
    assert set(REQUIRED) <= set(SHIPPED)
    assert {"go1", "go2"} & set(SHIPPED)
    root, version = robots.data_root()
    assert (root.parent / "package.xml").is_file() and version


@pytest.mark.parametrize("spine", [False, True], ids=["rigid", "spine"])
@pytest.mark.parametrize("robot", SHIPPED)
def test_mass_legs_and_pitch_inertia_are_the_sources(robot, spine):
    pm, data, legs = _source(robot)
    m, path = ps.derive_model(robot, spine=spine)
    assert path.is_file() and m.name == robot + ("_spine" if spine else "")
    assert m.kind == ("articulated" if spine else "rigid")
    # total mass: the source's, every body counted
    assert m.total_mass == pytest.approx(sum(i.mass for i in pm.inertias), rel=1e-12)
    # leg lengths: the x-z offsets hip -> knee -> foot frame of each source leg
    xz = [0, 2]
    hips = sorted(legs, key=lambda leg: data.oMi[leg[0]].translation[0])
    dm = m.pin_model
    for side, pair in (("rear", hips[:2]), ("front", hips[2:])):
        thigh = np.linalg.norm(dm.jointPlacements[dm.getJointId(f"knee_{side}")].translation)
        shank = np.linalg.norm(dm.frames[dm.getFrameId(f"foot_{side}")].placement.translation)
        for hip, knee, foot in pair:
            assert thigh == pytest.approx(np.linalg.norm((data.oMi[knee].translation - data.oMi[hip].translation)[xz]),
                                          abs=1e-9)
            assert shank == pytest.approx(np.linalg.norm((data.oMf[foot].translation - data.oMi[knee].translation)[xz]),
                                          abs=2e-4)  # anymal_c's URDF puts one foot 0.1 mm off its mirror image
        mean = np.mean([(data.oMf[f].translation - data.oMi[k].translation)[xz] for _, k, f in pair], axis=0)
        assert shank == pytest.approx(np.linalg.norm(mean), abs=1e-12)
    # hip-to-hip length: the hip flexion joints'
    a = np.linalg.norm(dm.jointPlacements[dm.getJointId("hip_front")].translation)
    assert 2 * a == pytest.approx(np.mean([data.oMi[h].translation[0] for h, _, _ in hips[2:]])
                                  - np.mean([data.oMi[h].translation[0] for h, _, _ in hips[:2]]), abs=1e-12)
    # whole-body pitch inertia about the centre of mass at the nominal pose, summed over the source's bodies
    source = [(pm.inertias[j].mass, data.oMi[j].act(pm.inertias[j]).lever, data.oMi[j].act(pm.inertias[j]).inertia)
              for j in range(pm.njoints) if pm.inertias[j].mass > 0]
    d = robots.derivation(robot, spine)
    qp = m.cmap.P @ np.array(d.nominal)
    dd = dm.createData()
    pin.ccrba(dm, dd, qp, np.zeros(dm.nv))  # Pinocchio's centroidal composite inertia of the derived model
    assert dd.Ig.inertia[1, 1] == pytest.approx(_pitch_inertia(source), abs=1e-9)
    assert dd.Ig.mass == pytest.approx(m.total_mass, rel=1e-12)
    # ... because in the nominal pose every point sits where the source's lumped pair has it
    points = m.points(np.array(d.nominal))
    for side, pair in (("rear", hips[:2]), ("front", hips[2:])):
        for name, pick in ((f"hip_{side}", lambda leg: data.oMi[leg[0]].translation),
                           (f"knee_{side}", lambda leg: data.oMi[leg[1]].translation),
                           (f"foot_{side}", lambda leg: data.oMf[leg[2]].translation)):
            np.testing.assert_allclose(points[name], np.mean([pick(leg)[xz] for leg in pair], axis=0), atol=1e-12)
    com = sum(b[0] * b[1] for b in source) / m.total_mass
    np.testing.assert_allclose(m.com(np.array(d.nominal)), com[xz], atol=1e-12)


def test_spine_split_and_derived_urdf_details():
    d, r = robots.derivation("go2", spine=True), robots.derivation("go2")
    halves = list(d.torso.values())
    assert sum(b.mass for b in halves) == pytest.approx(r.torso["torso"].mass, rel=1e-12)
    assert robots.lump([robots.Body(b.mass, b.com, b.inertia) for b in halves]).inertia == pytest.approx(
        r.torso["torso"].inertia, rel=1e-12)  # the halves' frames are the torso's (origin at the spine joint)
    assert d.torso["rear_torso"].com[0] < 0 < d.torso["front_torso"].com[0]
    m, _ = ps.derive_model("go2", spine=True)
    spine = m.pin_model.jointPlacements[m.pin_model.getJointId("spine")].translation
    assert np.allclose(spine, 0.0)  # at the hips' midpoint
    assert ps.load_model("go2_spine") is m  # cached by name
    text = robots.urdf_text(d)
    assert 'name="pinospine_go2_spine"' in text and "example-robot-data" in text and "package://" not in text


def test_derive_model_writes_where_asked_and_loads_back(tmp_path):
    m, path = ps.derive_model("solo12", path=tmp_path / "sub" / "mine.urdf")
    assert path == tmp_path / "sub" / "mine.urdf" and path.is_file()
    copy = ps.load_model(path)
    assert copy.name == "mine" and m.name == "solo12"
    assert copy.parameters() == m.parameters()
    assert robots.froude_scale(copy) == robots.froude_scale(m)  # a copy is a derived model too
    mtime = path.stat().st_mtime_ns
    ps.derive_model("solo12", path=path)
    assert path.stat().st_mtime_ns == mtime  # unchanged: not rewritten
    _, cached = ps.derive_model("solo12")
    assert cached == robots.cache_dir() / "solo12.urdf" and cached.read_text() == path.read_text()
    assert str(tmp_path) in str(cached)  # the XDG cache of this test
    with pytest.raises(ps.ModelError, match="directory"):
        ps.derive_model("solo12", path=tmp_path)
    with pytest.raises(ps.ModelError, match="spine must be True or False"):
        ps.derive_model("solo12", spine="yes")


def test_a_robot_the_wheel_lacks_is_named(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(robots.ROBOTS, "spot", ("spot_description/urdf/spot.urdf", "Boston Dynamics Spot"))
    with pytest.raises(ps.ModelError, match=r"robot 'spot': the installed example-robot-data .* does not ship it"):
        ps.derive_model("spot")
    with pytest.raises(ps.ModelError, match="'spot'"):
        ps.load_model("spot_spine")
    assert robots.available()["spot"] is None
    assert main(["models", "derive", "spot", "-o", str(tmp_path / "spot.urdf")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "spot" in err[0] and "does not ship" in err[0] and "Traceback" not in err[0]
    assert not (tmp_path / "spot.urdf").exists()
    assert main(["models", "list"]) == 0
    out = capsys.readouterr().out
    assert "spot" in out and "not shipped" in out and "solo12" in out
    with pytest.raises(ps.ModelError, match="robot must be one of"):
        ps.derive_model("spot_mini")


def test_no_example_robot_data_is_one_clear_error(monkeypatch):
    import importlib.metadata as md

    def missing(name):
        raise md.PackageNotFoundError(name)

    monkeypatch.setattr(md, "distribution", missing)
    with pytest.raises(ps.ModelError, match="example-robot-data is not installed"):
        robots.derivation("solo12")
    assert set(robots.available().values()) == {None}


@pytest.mark.parametrize("robot", ["solo12", "a1", "anymal_c"])
@pytest.mark.parametrize("spine", [False, True], ids=["rigid", "spine"])
def test_flight_and_scaled_default_seed_end_to_end(robot, spine):
    name = robot + ("_spine" if spine else "")
    m = ps.load_model(name)
    # a flight: the centre of mass falls freely, the angular momentum about it is kept
    q0 = np.array(robots.derivation(robot, spine).nominal)
    q0[1] += 1.0
    qd0 = np.zeros(m.n)
    qd0[0], qd0[1], qd0[2] = 3.0, 1.0, 0.5
    qd0[-1] = -2.0
    traj = ps.simulate_phase(m, "flight", q0, qd0, 0.2)
    c0, v0 = m.com(q0), m.com_velocity(q0, qd0)
    for t, q, qd in zip(traj.t, traj.q, traj.qd, strict=True):
        np.testing.assert_allclose(m.com(q), c0 + v0 * t + [0.0, -0.5 * ps.GRAVITY * t * t], atol=1e-8)
        np.testing.assert_allclose(m.momentum(q, qd)[2], m.momentum(q0, qd0)[2], atol=1e-8)
    # the default seed at the Froude-scaled reference point, evaluated end to end
    s = robots.froude_scale(m)
    speed, sf = sweep_module.reference(name)
    assert speed == pytest.approx(7.5 * s, abs=5e-4)
    assert sf == pytest.approx((3.0 if spine else 1.5) / s, abs=5e-4)
    x = ps.default_seed(m)
    np.testing.assert_array_equal(x, ps.default_seed(m, speed, sf))
    g = ps.evaluate_gait(m, speed, sf, x, table=False)
    assert g.complete and math.isfinite(g.cost_of_transport) and g.model == name
    assert g.stride_length == pytest.approx(speed / sf)
    torques = decision.default_torques(m)
    k = m.total_mass * robots.leg_length(m) / (24.0 * 0.6)
    # scaled by M g L, as the torque bound is (dynamic similarity): never clipped
    assert torques == {j: pytest.approx(v * k) for j, v in decision.DEFAULT_TORQUES.items()}
    limits = ps.physical_limits(m)
    assert limits.torque == pytest.approx(60.0 * k) and decision.torque_limit(m) == limits.torque
    assert limits.touchdown_foot_speed == pytest.approx(0.5 * s)  # s = sqrt(L / 0.6 m)
    ankle = {c.bound for c in g.constraint_values if c.name == "ankle_impulse"}
    assert ankle == {limits.ankle_impulse}  # the checks are made against the robot's own bounds
    assert g.active_torques == torques
    doc = json.loads(g.to_json())
    # the stride re-evaluates from its JSON: its end states to the fixed points' tolerance, so
    # eq. 3.11's work to 1e-8; the default cost's stance torque work is a total variation over
    # trajectory samples, whose grid the re-evaluation may refine, so it agrees to ~1e-3 (the
    # resolution tests/recheck.py allows it against a fine quadrature; measured here up to 4e-4)
    again = ps.reevaluate(doc, samples_per_step=1)
    assert again.metrics["kinetic_energy_work"] == pytest.approx(g.metrics["kinetic_energy_work"], rel=1e-8)
    assert again.cost_of_transport == pytest.approx(g.cost_of_transport, rel=1e-3)


def test_quick_search_on_a_derived_robot_finds_a_feasible_gait(tmp_path):
    # (under A1's own bounds at dynamic similarity the annealing alone ends a little infeasible at
    # this budget; its local refinement reaches a feasible gait)
    speed, sf = sweep_module.reference("a1")
    r = ps.search_gait("a1", speed, sf, budget="quick", rng=0, progress=False, refine=True)
    assert r.best.feasible and r.best.model == "a1"
    assert 0.0 < r.best.cost_of_transport < 1.0
    r.best.to_json(tmp_path / "a1.json")
    again = ps.reevaluate(tmp_path / "a1.json")
    assert again.feasible and again.cost_of_transport == pytest.approx(r.best.cost_of_transport, rel=1e-8)
    from pinospine.playback import gait_page

    page = gait_page(r.best, tmp_path / "a1.html")
    assert (tmp_path / "a1.html").is_file() and page is not None


def test_froude_scaled_grids_and_builtins_unchanged():
    s = robots.froude_scale("solo12")
    assert s == pytest.approx(math.sqrt(0.32 / 0.6), rel=1e-12)
    pts = sweep_module.grid(["solo12", "solo12_spine"], preset="paper")
    rigid = {(p.speed, p.stride_frequency) for p in pts if p.model == "solo12"}
    spine = {(p.speed, p.stride_frequency) for p in pts if p.model == "solo12_spine"}
    assert {v for v, _ in rigid} == {round(v * s, 3) for v in sweep_module.PAPER_SPEEDS}
    assert {f for _, f in rigid} == {round(f / s, 3) for f in sweep_module.PAPER_FREQUENCIES["rigid"]}
    assert {f for _, f in spine} == {round(f / s, 3) for f in sweep_module.PAPER_FREQUENCIES["articulated"]}
    assert len(rigid) == 56 and len(spine) == 77
    assert pts[0] == sweep_module.SweepPoint("solo12", 5.477, 2.054)  # nearest-first from the scaled reference
    assert sweep_module.reference("solo12_spine") == (5.477, 4.108)
    # the built-in models: the dissertation's grid and reference points, exactly
    for name in ("rigid", "articulated"):
        assert robots.froude_scale(name) == 1.0 and robots.froude_scale(ps.load_model(name)) == 1.0
        assert sweep_module.reference(name) == sweep_module.REFERENCE[name]
        got = {(p.speed, p.stride_frequency) for p in sweep_module.grid([name], preset="paper")}
        assert got == {(v, f) for v in sweep_module.PAPER_SPEEDS for f in sweep_module.PAPER_FREQUENCIES[name]}
        m = ps.load_model(name)
        assert decision.default_torques(m) == decision.DEFAULT_TORQUES
        np.testing.assert_array_equal(ps.default_seed(m), ps.default_seed(m, 7.5, 1.5 if name == "rigid" else 3.0))
        for e, raw in zip(decision.seed_library(m), [e for e in decision._library() if e["model"] == name],
                          strict=True):
            assert e["decision"].tolist() == raw["decision"] and e["speed"] == raw["speed"]


def test_shipped_seeds_are_froude_scaled_for_a_derived_model():
    m, base = ps.load_model("go2"), ps.load_model("rigid")
    s, k = robots.froude_scale(m), robots.torque_scale(m)
    n = decision.decision_size(m)
    for e, b in zip(decision.seed_library(m), decision.seed_library(base), strict=True):
        assert e["speed"] == pytest.approx(b["speed"] * s, abs=1e-6)
        assert e["stride_frequency"] == pytest.approx(b["stride_frequency"] / s, abs=1e-6)
        np.testing.assert_array_equal(e["decision"][:n - 1], b["decision"][:n - 1])  # angles
        assert e["decision"][n - 1] == pytest.approx(b["decision"][n - 1] * s * s)  # the foot plant (m)
        np.testing.assert_allclose(e["decision"][-2:], np.clip(b["decision"][-2:] * k, -60, 60))


def test_builtin_search_keeps_its_fingerprint():
    """The quick annealing at the rigid reference point ends where it always has. Not to the
    last bit across machines: numpy's OpenBLAS picks its kernels by CPU (measured: an AMD EPYC
    without AVX-512 ends at 0.15144624335968981, 3e-14 from the machines the fingerprint was
    taken on); any change to the search or the evaluation moves it by far more."""
    r = ps.search_gait("rigid", 7.5, 1.5, budget="quick", rng=0, progress=False, refine=False,
                       formulation=pinospine.formulation.LEGACY)
    assert r.best.cost_of_transport == pytest.approx(0.1514462433596655, rel=1e-12, abs=0.0)


def test_sweep_takes_a_derived_model_by_name(tmp_path, monkeypatch):
    """The sweep's grid for a derived name is the scaled one; the points are searched by name
    (here with a 6-evaluation budget: the pipeline, not the optimum)."""
    rep = ps.sweep(["solo12"], preset="quick", budget=6, db=tmp_path / "r.sqlite", workers=1, progress=False,
                   refine=False)
    assert not rep.failed
    assert {(d["model"], d["speed"], d["stride_frequency"]) for d in rep.done} == {
        ("solo12", 5.477, 2.054), ("solo12", 5.477, 2.876)}
    with ps.ResultStore(tmp_path / "r.sqlite") as store:
        rows = store.points("solo12", with_gait=True)
    assert rows and all(json.loads(r["gait"])["model"] == "solo12" for r in rows)
    with pytest.raises(ps.PinospineError, match="model must be one of"):
        ps.sweep(["solo13"], db=tmp_path / "x.sqlite", progress=False)


def test_cli_models_list_and_derive(tmp_path, capsys):
    assert main(["models", "list"]) == 0
    out = capsys.readouterr().out
    for robot in SHIPPED:
        assert robot in out
    assert main(["models", "derive", "anymal_b", "--spine", "-o", str(tmp_path / "ab.urdf")]) == 0
    out = capsys.readouterr().out
    assert "anymal_b_spine" in out and "ab.urdf" in out and "Froude scale" in out
    assert ps.load_model(tmp_path / "ab.urdf").kind == "articulated"
    assert main(["info", "--model", "anymal_b"]) == 0
    assert "anymal_b" in capsys.readouterr().out
    db = tmp_path / "r.sqlite"
    assert main(["sweep", "--model", "solo12_spine", "--budget", "4", "--no-refine", "--workers", "1", "--db", str(db),
                 "--quiet"]) == 0
    with ps.ResultStore(db) as store:
        assert {(r["model"], r["speed"], r["stride_frequency"]) for r in store.points()} == {
            ("solo12_spine", 5.477, 4.108), ("solo12_spine", 5.477, 4.93)}


def test_docs_robots_tables_are_generated():
    """docs/robots.md's tables are what tools/robots_table.py makes of the models and of the
    stored quick-budget results (docs/robots/quick.csv)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "tools" / "robots_table.py"
    spec = importlib.util.spec_from_file_location("robots_table", path)
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    assert tool.CSV.is_file()
    assert tool.main(["--check"]) == 0, "run python tools/robots_table.py"
