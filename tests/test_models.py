"""Models: kinematics against the closed forms of CONVENTIONS §1, physical laws, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import pinned_velocity, random_state

import pinospine as ps

A, L1, L2 = 0.3, 0.3, 0.3
G = 9.81


def d(phi):
    return np.array([np.sin(phi), -np.cos(phi)])


def closed_form_points(kind, q):
    """Hips, knees and feet from the formulas of CONVENTIONS §1 (written out by hand here)."""
    base = q[:2]
    if kind == "rigid":
        th1 = th2 = q[2]
        a1, a2, a3, a4 = q[3:]
    else:
        th1, th2 = q[2], q[3]
        a1, a2, a3, a4 = q[4:]
    hip_r = base - A * np.array([np.cos(th1), np.sin(th1)])
    hip_f = base + A * np.array([np.cos(th2), np.sin(th2)])
    knee_r = hip_r + L2 * d(th1 + a2)
    knee_f = hip_f + L2 * d(th2 + a3)
    return {"hip_rear": hip_r, "hip_front": hip_f, "knee_rear": knee_r, "knee_front": knee_f,
            "foot_rear": knee_r + L1 * d(th1 + a1), "foot_front": knee_f + L1 * d(th2 + a4)}


def test_names(model):
    assert model.coordinates == ps.COORDINATES[model.kind]
    assert model.joints == ps.JOINTS[model.kind]
    assert model.total_mass == pytest.approx(24.0, abs=1e-12)
    assert model.n == len(model.coordinates)


def test_points_match_closed_form(model):
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, _ = random_state(model, rng, spread=1.5)
        pts = model.points(q)
        ref = closed_form_points(model.kind, q)
        for name, p in ref.items():
            np.testing.assert_allclose(pts[name], p, atol=1e-13, err_msg=name)
        feet = model.feet(q)
        np.testing.assert_allclose(feet["rear"], ref["foot_rear"], atol=1e-13)
        np.testing.assert_allclose(feet["front"], ref["foot_front"], atol=1e-13)


def test_com_closed_form(model):
    rng = np.random.default_rng(2)
    q, _ = random_state(model, rng, spread=1.2)
    p = closed_form_points(model.kind, q)
    if model.kind == "rigid":
        torso = [(15.0, q[:2])]
    else:
        torso = [(7.5, q[:2] - A / 2 * np.array([np.cos(q[2]), np.sin(q[2])])),
                 (7.5, q[:2] + A / 2 * np.array([np.cos(q[3]), np.sin(q[3])]))]
    legs = [(2.25, (p["hip_rear"] + p["knee_rear"]) / 2), (2.25, (p["knee_rear"] + p["foot_rear"]) / 2),
            (2.25, (p["hip_front"] + p["knee_front"]) / 2), (2.25, (p["knee_front"] + p["foot_front"]) / 2)]
    com = sum(mi * ci for mi, ci in torso + legs) / 24.0
    np.testing.assert_allclose(model.com(q), com, atol=1e-13)
    assert model.potential_energy(q) == pytest.approx(24.0 * G * com[1], rel=1e-12)


def test_mass_matrix_symmetric_positive_and_energy(model):
    rng = np.random.default_rng(3)
    q, qd = random_state(model, rng)
    M = model.mass_matrix(q)
    np.testing.assert_allclose(M, M.T, atol=1e-14)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    assert model.kinetic_energy(q, qd) == pytest.approx(0.5 * qd @ M @ qd, rel=1e-12)
    # translational block is the total mass
    np.testing.assert_allclose(M[:2, :2], 24.0 * np.eye(2), atol=1e-12)


def test_flight_com_falls_at_g_and_momentum_laws(model):
    """In flight the COM accelerates at -g and L about the COM is constant, whatever the joint
    torques: checked by finite differences of the momentum along the computed acceleration."""
    rng = np.random.default_rng(4)
    for torques in (None, {j: rng.normal(0, 30) for j in model.joints}):
        q, qd = random_state(model, rng)
        qdd = model.flight_acceleration(q, qd, torques)
        h = 1e-6
        dh = (model.momentum(q + h * qd + 0.5 * h * h * qdd, qd + h * qdd)
              - model.momentum(q - h * qd + 0.5 * h * h * qdd, qd - h * qdd)) / (2 * h)
        np.testing.assert_allclose(dh, [0.0, -24.0 * G, 0.0], atol=2e-5)


def test_joint_torques_change_no_momentum(model):
    rng = np.random.default_rng(5)
    q, qd = random_state(model, rng)
    M = model.mass_matrix(q)
    for joint in model.joints:
        tau = model.torque_vector({joint: 1.0})
        dqd = np.linalg.solve(M, tau)  # velocity change of a unit joint impulse
        np.testing.assert_allclose(model.momentum(q, qd + dqd) - model.momentum(q, qd), 0.0, atol=1e-12)


@pytest.mark.parametrize("foot", ps.FEET)
def test_stance_foot_fixed_and_force_balance(model, foot):
    rng = np.random.default_rng(6)
    q, qd = random_state(model, rng)
    qd = pinned_velocity(model, q, qd, foot)
    torques = {j: rng.normal(0, 20) for j in model.joints}
    qdd, F = model.stance_acceleration(q, qd, foot, torques)
    # foot acceleration zero: d/dt (J qd) by central differences along the motion
    h = 1e-6
    vf = lambda s: model.foot_velocity(q + s * qd + 0.5 * s * s * qdd, qd + s * qdd, foot)  # noqa: E731
    np.testing.assert_allclose((vf(h) - vf(-h)) / (2 * h), 0.0, atol=1e-5)
    # ground force = rate of total linear momentum minus weight
    mom = lambda s: model.momentum(q + s * qd + 0.5 * s * s * qdd, qd + s * qdd)  # noqa: E731
    dp = (mom(h) - mom(-h)) / (2 * h)
    np.testing.assert_allclose(F, dp[:2] + [0.0, 24.0 * G], rtol=1e-6, atol=1e-4)


def test_stance_rejects_moving_foot(model):
    q, qd = random_state(model, np.random.default_rng(7))
    with pytest.raises(ps.PinospineError, match="qd"):
        model.stance_acceleration(q, qd, "rear")


@pytest.mark.parametrize("foot", ps.FEET)
def test_transition_impulses_reproduce_jump(model, foot):
    rng = np.random.default_rng(8)
    q, qd0 = random_state(model, rng)
    qd1 = qd0 + rng.normal(0, 1.0, model.n)
    imp = model.transition_impulses(q, qd0, qd1, foot)
    M = model.mass_matrix(q)
    gen = model.torque_vector(imp.joints) + model.foot_jacobian(q, foot).T @ imp.force
    # the ankle torque's generalized force: gradient of the stance lower leg's absolute angle
    k = model.coordinates.index("alpha1" if foot == "rear" else "alpha4")
    th = model.coordinates.index("theta" if model.kind == "rigid" else ("theta1" if foot == "rear" else "theta2"))
    ankle = np.zeros(model.n)
    ankle[k] = ankle[th] = 1.0
    gen = gen + ankle * imp.ankle
    np.testing.assert_allclose(gen, M @ (qd1 - qd0), atol=1e-10)
    zero = model.transition_impulses(q, qd0, qd0, foot)
    assert max(abs(v) for v in zero.joints.values()) < 1e-12
    assert np.all(np.abs(zero.force) < 1e-12) and abs(zero.ankle) < 1e-12


def test_midflight_impulses(model):
    rng = np.random.default_rng(9)
    q, qd0 = random_state(model, rng)
    imps = {j: rng.normal(0, 2.0) for j in model.joints}
    qd1 = qd0 + np.linalg.solve(model.mass_matrix(q), model.torque_vector(imps))
    imp = model.transition_impulses(q, qd0, qd1)
    assert imp.force is None and imp.ankle is None
    for j in model.joints:
        assert imp.joints[j] == pytest.approx(imps[j], abs=1e-9)
    bad = qd1.copy()
    bad[0] += 0.1  # forward speed change: not producible by joint impulses
    with pytest.raises(ps.ImpulseError, match="momenta"):
        model.transition_impulses(q, qd0, bad)


@pytest.mark.parametrize("foot", ps.FEET)
def test_touchdown_plastic(model, foot):
    rng = np.random.default_rng(10)
    q, qd = random_state(model, rng)
    after = model.touchdown(q, qd, foot)
    np.testing.assert_allclose(model.foot_velocity(q, after, foot), 0.0, atol=1e-12)
    assert model.kinetic_energy(q, after) <= model.kinetic_energy(q, qd) + 1e-12
    # only the foot impulse acts: the jump's impulses have zero joint and ankle parts
    imp = model.transition_impulses(q, qd, after, foot)
    assert max(abs(v) for v in imp.joints.values()) < 1e-9 and abs(imp.ankle) < 1e-9


def test_bad_input(tmp_path):
    with pytest.raises(ps.ModelError, match="model"):
        ps.load_model("quadruped9000")
    with pytest.raises(ps.ModelError, match="does not exist"):
        ps.load_model(tmp_path / "missing.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(ps.ModelError, match="malformed"):
        ps.load_model(bad)
    other = tmp_path / "other.urdf"
    other.write_text("<robot name='x'><link name='a'/></robot>")
    with pytest.raises(ps.ModelError, match="missing joint"):
        ps.load_model(other)
    m = ps.load_model("rigid")
    with pytest.raises(ps.PinospineError, match=r"q must have shape \(7,\)"):
        m.mass_matrix(np.zeros(6))
    with pytest.raises(ps.PinospineError, match="q must be finite"):
        m.com([np.nan] * 7)
    with pytest.raises(ps.PinospineError, match="qd"):
        m.flight_acceleration(np.zeros(7), np.zeros(3))
    with pytest.raises(ps.PinospineError, match="foot"):
        m.touchdown(np.zeros(7), np.zeros(7), "middle")
    with pytest.raises(ps.PinospineError, match="unknown joint 'spine'"):
        m.flight_acceleration(np.zeros(7), np.zeros(7), {"spine": 1.0})
    with pytest.raises(ps.PinospineError, match="must be finite"):
        m.flight_acceleration(np.zeros(7), np.zeros(7), {"hip_rear": float("inf")})
    assert isinstance(ps.PinospineError("x"), ValueError)


def test_custom_urdf_path_loads(tmp_path):
    src = ps.models.urdf_path("articulated")
    dst = tmp_path / "copy.urdf"
    dst.write_text(src.read_text())
    m = ps.load_model(dst)
    assert m.kind == "articulated" and m.name == "copy"
