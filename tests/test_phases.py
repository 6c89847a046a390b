"""Phase simulation: conservation laws, an independent integration, the pinned foot."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import pinned_velocity, random_state
from reference import lagrange
from scipy.integrate import solve_ivp

import pinospine as ps

TORSO_HALF = 0.4625 / 8


def reference(model):
    """The independent sympy derivation (tests/reference) of the same model."""
    return lagrange.get_model(model.kind, TORSO_HALF) if model.kind == "articulated" else lagrange.get_model("rigid")


def flight_state(model, rng):
    q, qd = random_state(model, rng, spread=0.5, vscale=1.5)
    qd[0] = rng.uniform(6.0, 9.0)
    return q, qd


def test_flight_conserves_momentum_and_energy(model):
    rng = np.random.default_rng(11)
    q0, qd0 = flight_state(model, rng)
    tr = ps.simulate_phase(model, "flight", q0, qd0, 0.2)
    assert tr.ground_force is None and tr.phase == "flight"
    assert tr.t[0] == 0.0 and tr.t[-1] == pytest.approx(0.2, abs=1e-15)
    p0 = model.momentum(q0, qd0)
    e0 = model.kinetic_energy(q0, qd0) + model.potential_energy(q0)
    for t, q, qd in zip(tr.t, tr.q, tr.qd, strict=True):
        p = model.momentum(q, qd)
        np.testing.assert_allclose(p, p0 + [0.0, -24.0 * 9.81 * t, 0.0], atol=1e-9)
        e = model.kinetic_energy(q, qd) + model.potential_energy(q)
        assert e == pytest.approx(e0, abs=1e-9)


def test_flight_matches_independent_integration(model):
    """End state vs scipy's adaptive DOP853 at rtol 1e-12 on the sympy equations of motion."""
    ref = reference(model)
    rng = np.random.default_rng(12)
    q0, qd0 = flight_state(model, rng)
    torques = {j: rng.normal(0.0, 10.0) for j in model.joints}
    n = model.n

    def rhs(_t, x):
        return np.concatenate([x[n:], ref.flight_acceleration(x[:n], x[n:], torques)])

    sol = solve_ivp(rhs, (0.0, 0.15), np.concatenate([q0, qd0]), method="DOP853", rtol=1e-12, atol=1e-12)
    tr = ps.simulate_phase(model, "flight", q0, qd0, 0.15, torques)
    np.testing.assert_allclose(tr.q[-1], sol.y[:n, -1], atol=1e-9)
    np.testing.assert_allclose(tr.qd[-1], sol.y[n:, -1], atol=1e-8)


def stance_start(model, foot, rng):
    q, qd = random_state(model, rng, spread=0.35, vscale=1.0)
    q[1] -= model.feet(q)[foot][1]  # stance foot on the ground
    return q, pinned_velocity(model, q, qd, foot)


@pytest.mark.parametrize("foot", ps.FEET)
def test_stance_foot_pinned_and_energy_balance(model, foot):
    rng = np.random.default_rng(13)
    q0, qd0 = stance_start(model, foot, rng)
    hip = f"hip_{foot}"
    G = 60.0 if foot == "rear" else -45.0
    tr = ps.simulate_phase(model, f"{foot}_stance", q0, qd0, 0.06, {hip: G})
    ground = model.feet(q0)[foot]
    drift = max(np.max(np.abs(model.feet(q)[foot] - ground)) for q in tr.q)
    assert drift < 1e-9
    assert all(np.max(np.abs(model.foot_velocity(q, qd, foot))) < 1e-9 for q, qd in zip(tr.q, tr.qd, strict=True))
    # a constant hip torque does work G * (change of the relative angle it drives); the pinned
    # foot and the passive ankle do none
    angle = model.coordinates.index("alpha2" if foot == "rear" else "alpha3")
    work = G * (tr.q[:, angle] - tr.q[0, angle])
    energy = np.array([model.kinetic_energy(q, qd) + model.potential_energy(q) for q, qd in zip(tr.q, tr.qd,
                                                                                                   strict=True)])
    np.testing.assert_allclose(energy - energy[0], work, atol=1e-8)


@pytest.mark.parametrize("foot", ps.FEET)
def test_stance_matches_independent_integration(model, foot):
    """End state and ground force vs an adaptive integration of the sympy KKT stance equations
    (full coordinates, Lagrange multipliers): a second formulation and a second integrator."""
    ref = reference(model)
    rng = np.random.default_rng(14)
    q0, qd0 = stance_start(model, foot, rng)
    torques = {"hip_rear": 60.0} if foot == "rear" else {"hip_front": -45.0}
    n = model.n

    def rhs(_t, x):
        return np.concatenate([x[n:], ref.stance_acceleration(x[:n], x[n:], foot, torques)[0]])

    sol = solve_ivp(rhs, (0.0, 0.06), np.concatenate([q0, qd0]), method="DOP853", rtol=1e-12, atol=1e-12)
    tr = ps.simulate_phase(model, f"{foot}_stance", q0, qd0, 0.06, torques)
    np.testing.assert_allclose(tr.q[-1], sol.y[:n, -1], atol=1e-9)
    np.testing.assert_allclose(tr.qd[-1], sol.y[n:, -1], atol=1e-8)
    _, F = ref.stance_acceleration(sol.y[:n, -1], sol.y[n:, -1], foot, torques)
    np.testing.assert_allclose(tr.ground_force[-1], F, rtol=1e-7, atol=1e-6)


def test_default_accuracy_is_converged(model):
    """The default steps (20 ms flight, 2.5 ms stance, 8th order) are converged on these random phases: a
    2.5 ms step changes the end state < 1e-11."""
    rng = np.random.default_rng(15)
    for phase in ("flight", "rear_stance", "front_stance"):
        if phase == "flight":
            q0, qd0 = flight_state(model, rng)
        else:
            q0, qd0 = stance_start(model, phase.split("_")[0], rng)
        a = ps.simulate_phase(model, phase, q0, qd0, 0.12, samples_per_step=1)
        b = ps.simulate_phase(model, phase, q0, qd0, 0.12, max_step=0.0025, samples_per_step=1)
        np.testing.assert_allclose(a.q[-1], b.q[-1], atol=1e-11)


def test_bad_phase_input(model):
    q, qd = random_state(model, np.random.default_rng(16))
    with pytest.raises(ps.PinospineError, match="phase"):
        ps.simulate_phase(model, "swimming", q, qd, 0.1)
    with pytest.raises(ps.PinospineError, match="duration"):
        ps.simulate_phase(model, "flight", q, qd, -0.1)
    with pytest.raises(ps.PinospineError, match="qd0"):
        ps.simulate_phase(model, "rear_stance", q, qd, 0.1)  # foot not at rest
    with pytest.raises(ps.PinospineError, match="q0"):
        ps.simulate_phase(model, "flight", q[:-1], qd, 0.1)


def test_touchdown_event_matches_ballistic_time():
    """A rigid body dropped level with legs locked straight hits the ground when the free-fall
    law says: z_foot(t) = z0 - l + vz t - g t^2 / 2 (legs move with the torso when all rates
    are equal and there is no rotation)."""
    m = ps.load_model("rigid")
    q0 = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    qd0 = np.array([7.5, 0.8, 0.0, 0.0, 0.0, 0.0, 0.0])
    ev = ps.find_event(m, "flight", q0, qd0, 1.0, "rear_touchdown")
    z0 = 1.0 - 0.6
    t = (0.8 + np.sqrt(0.8 ** 2 + 2 * 9.81 * z0)) / 9.81
    assert ev is not None and ev.time == pytest.approx(t, abs=1e-10)
    assert abs(m.feet(ev.q)["rear"][1]) < 1e-9
    assert ps.find_event(m, "flight", q0, qd0, 0.1, "rear_touchdown") is None
    with pytest.raises(ps.PinospineError, match="cannot happen"):
        ps.find_event(m, "flight", q0, qd0, 0.1, "liftoff")


def test_liftoff_event(model):
    """In a passive stance with the body falling forward the ground force eventually vanishes;
    the event is where the simulated force crosses zero."""
    rng = np.random.default_rng(17)
    q0, qd0 = stance_start(model, "rear", rng)
    ev = ps.find_event(model, "rear_stance", q0, qd0, 0.5, "liftoff")
    assert ev is not None and 0.3 < ev.time < 0.5
    assert abs(ev.ground_force[1]) < 1e-6
    tr = ps.simulate_phase(model, "rear_stance", q0, qd0, ev.time, samples_per_step=8)
    assert np.all(tr.ground_force[:-1, 1] > -1e-6)


@pytest.mark.parametrize("phase", ["flight", "front_stance", "rear_stance"])
def test_trajectory_feet_and_pinned_foot(model, phase):
    """A trajectory's feet equal the flight model's forward kinematics of its thesis states, and in
    stance the pinned foot stays on its ground point with zero velocity (the base state is read
    from the stance tree: this checks it from the other model)."""
    rng = np.random.default_rng(16)
    if phase == "flight":
        q0, qd0 = random_state(model, rng, spread=0.3, vscale=1.0)
    else:
        q0, qd0 = stance_start(model, phase.split("_")[0], rng)
    tr = ps.simulate_phase(model, phase, q0, qd0, 0.05, {"hip_rear": 20.0})
    along = model.feet_along(tr.q)
    for f in ("rear", "front"):
        np.testing.assert_allclose(tr.feet[f], along[f], atol=1e-12)
    if phase != "flight":
        foot = phase.split("_")[0]
        np.testing.assert_allclose(tr.feet[foot], np.tile(tr.foot_point, (len(tr.t), 1)), atol=1e-12)
        for q, qd in zip(tr.q, tr.qd, strict=True):
            assert np.abs(model.foot_velocity(q, qd, foot)).max() < 1e-11


@pytest.mark.parametrize("foot", ps.FEET)
def test_stance_ground_force_helper_matches_the_kernel_on_fresh_data(model, foot, monkeypatch):
    """``StanceModel.ground_force`` places the ankle itself (``pin.rnea`` leaves the joint
    placements as it found them): on a fresh ``Data`` it agrees with the kernel's samples."""
    import pinocchio as pin

    from pinospine.phases import engine

    eng = engine(model)
    st = eng.stance[foot]
    rng = np.random.default_rng(3)
    Q, V, tau = rng.normal(size=st.nv) * 0.3, rng.normal(size=st.nv), rng.normal(size=st.nv) * 10
    _, _, F = eng.kernel.samples(f"{foot}_stance", Q[None], V[None], tau, eng.sample_points[f"{foot}_stance"][:1], 1)
    monkeypatch.setattr(st, "data", st.model.createData())  # a fresh Data (restored afterwards)
    a = pin.aba(st.model, st.model.createData(), Q, V, tau)
    np.testing.assert_allclose(st.ground_force(Q, V, a), F[0, 0:3:2], rtol=1e-10, atol=1e-9)
