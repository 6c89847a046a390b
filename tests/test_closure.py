"""The mid-flight closure's Newton on the apex pitch and the chord/Broyden fixed-point Newton.

Independent checks: the closure slope and the predicted fixed points at a new apex pitch
(derived from the flights' invariance under a whole-body pitch, closure.closure_tangents) are
compared with central finite differences of flights re-solved from scratch; the chord Newton's
fixed point is compared with scipy's MINPACK ``hybr`` root finder on plain shots (its own
finite-difference Jacobian and Broyden updates)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import root

import pinospine as ps
from pinospine import closure as C
from pinospine import geometry
from pinospine.cycle import PHASE_KIND
from pinospine.decision import library_seeds, split_decision
from pinospine.fixed_points import newton, newton_reference, refresh_jacobian, solve_fixed_point
from pinospine.formulation import LEGACY
from pinospine.phases import engine, n_steps_for

POINTS = {"rigid": 1.5, "articulated": 3.0}


def _extended(m, angles, geo, sl, delta):
    a1b = C.rotate_apex(m, angles["1b"], delta)
    q1b = np.concatenate([np.array([0.0, geo.apex_height]) - geometry.body_offsets(m, a1b)[0], a1b])
    shift = np.zeros(m.n)
    shift[0] = sl
    f1b = solve_fixed_point(m, "flight", q1b, geo.configs["2"], geo.durations["1b"], table=False)
    f1a = solve_fixed_point(m, "flight", geo.configs["1a"], q1b + shift, geo.durations["1a"], table=False)
    assert f1b.converged and f1a.converged
    dl = m.momentum(q1b, f1b.qd0)[2] - m.momentum(geo.configs["1a"], f1a.qd0)[2]
    return q1b, f1b, f1a, dl


@pytest.mark.parametrize("kind", ["rigid", "articulated"])
def test_closure_tangents_match_finite_differences(kind):
    m = ps.load_model(kind)
    sf = POINTS[kind]
    x = library_seeds(m, 7.5, sf)[0]
    angles, foot_front, _ = split_decision(m, x)
    geo = geometry.stride_geometry(m, 7.5, sf, angles, foot_front)
    sl = 7.5 / sf
    q1b, f1b, f1a, _ = _extended(m, angles, geo, sl, 0.0)
    f1b = refresh_jacobian(m, f1b, q1b)
    f1a = refresh_jacobian(m, f1a, geo.configs["1a"])
    slope, t1b, t1a = C.closure_tangents(m, q1b, geo.configs["2"], geo.configs["1a"], f1b, f1a)
    h = 1e-5
    _, b_p, a_p, dl_p = _extended(m, angles, geo, sl, h)
    _, b_m, a_m, dl_m = _extended(m, angles, geo, sl, -h)
    assert slope == pytest.approx((dl_p - dl_m) / (2 * h), rel=1e-6)
    np.testing.assert_allclose(t1b, (b_p.qd0 - b_m.qd0) / (2 * h), atol=1e-5 * np.max(np.abs(t1b)))
    np.testing.assert_allclose(t1a, (a_p.qd0 - a_m.qd0) / (2 * h), atol=1e-5 * np.max(np.abs(t1a)))


@pytest.mark.parametrize("kind", ["rigid", "articulated"])
def test_rotation_generator_is_the_derivative_of_the_apex_pitch(kind):
    m = ps.load_model(kind)
    angles = split_decision(m, library_seeds(m, 7.5, POINTS[kind])[0])[0]["1b"]

    def apex(delta):
        a = C.rotate_apex(m, angles, delta)
        return np.concatenate([np.array([0.0, 0.5]) - geometry.body_offsets(m, a)[0], a])

    h = 1e-6
    np.testing.assert_allclose(C.rotation_generator(m, apex(0.0)), (apex(h) - apex(-h)) / (2 * h), atol=1e-8)


@pytest.mark.parametrize("kind", ["rigid", "articulated"])
def test_closure_is_solved_to_its_tolerance(kind):
    m = ps.load_model(kind)
    sf = POINTS[kind]
    x = library_seeds(m, 7.5, sf)[0].copy()
    x[0] += 0.2  # start the closure 0.2 rad from its solution
    g = ps.evaluate_gait(m, 7.5, sf, x, table=False, formulation=LEGACY)
    assert g.complete
    assert abs(g.metrics["apex_pitch_correction"]) > 0.1
    dl = m.momentum(g.phases["1b"].q0, g.phases["1b"].qd0)[2] - m.momentum(g.phases["1a"].q0, g.phases["1a"].qd0)[2]
    assert abs(dl) <= 1e-9 * m.total_mass * 7.5 * 0.3


@pytest.mark.parametrize("kind", ["rigid", "articulated"])
@pytest.mark.parametrize("phase", ["flight", "rear_stance"])
def test_chord_newton_agrees_with_minpack(kind, phase):
    m = ps.load_model(kind)
    sf = POINTS[kind]
    g = ps.evaluate_gait(m, 7.5, sf, library_seeds(m, 7.5, sf)[0], table=False, formulation=LEGACY)
    label = "3" if phase == "flight" else "4"
    p = g.phases[label]
    eng = engine(m)
    if phase == "flight":
        q0s, target = m.cmap.to_pin(p.q0), m.cmap.to_pin(p.q1)
        v_exact = m.cmap.to_pin(p.qd0)
    else:
        st = eng.stance["rear"]
        q0s, v_exact = st.to_tree(p.q0, p.qd0)
        target = st.S @ p.q1[2:]
    tau = eng.system_torque(phase, p.torques)
    n = n_steps_for(p.duration, None, phase)
    guess = v_exact + 0.05 * np.linspace(-1.0, 1.0, len(v_exact))
    res = newton(eng.kernel, phase, q0s, target, p.duration, n, tau, guess)
    assert res.converged and res.residual <= 1e-10

    def f(v):
        return eng.kernel.shoot(phase, q0s, v, tau, p.duration, n, False).q1 - target

    ref = root(f, guess, method="hybr", options={"xtol": 1e-13})
    assert ref.success and np.max(np.abs(f(ref.x))) < 1e-9
    np.testing.assert_allclose(res.v, ref.x, atol=1e-8)


@pytest.mark.parametrize("kind", ["rigid", "articulated"])
@pytest.mark.parametrize("label", ["1b", "2", "3", "4", "1a"])
@pytest.mark.parametrize("offset", [0.0, 0.02, 0.3, 3.0])
def test_compiled_newton_follows_the_reference_loop(kind, label, offset):
    """The compiled kernel's one-call Newton makes the reference loop's decisions: same
    iterate, shot count and outcome (a far guess may fail: then with the same reason)."""
    m = ps.load_model(kind)
    eng = engine(m)
    if not hasattr(eng.kernel, "newton"):
        pytest.skip("compiled kernel not built")
    sf = POINTS[kind]
    g = ps.evaluate_gait(m, 7.5, sf, library_seeds(m, 7.5, sf)[0], table=False, formulation=LEGACY)
    p = g.phases[label]
    phase = PHASE_KIND[label]
    if phase == "flight":
        q0s, target, v_exact = m.cmap.to_pin(p.q0), m.cmap.to_pin(p.q1), m.cmap.to_pin(p.qd0)
    else:
        st = eng.stance[phase.split("_")[0]]
        q0s, v_exact = st.to_tree(p.q0, p.qd0)
        target = st.S @ p.q1[2:]
    tau = eng.system_torque(phase, p.torques)
    n = n_steps_for(p.duration, g.metrics["refined_max_step"].get(label), phase)
    guess = v_exact + offset * np.cos(np.arange(len(v_exact)))
    # a neighbour's Jacobian: the exact one at a point 0.05 away
    j0 = eng.kernel.shoot(phase, q0s, v_exact + 0.05, tau, p.duration, n, True).dq1_dv0
    for probe, jac0 in ((False, None), (True, None), (False, j0), (True, j0)):
        fast = newton(eng.kernel, phase, q0s, target, p.duration, n, tau, guess, probe=probe, jacobian0=jac0)
        ref = newton_reference(eng.kernel, phase, q0s, target, p.duration, n, tau, guess, probe=probe,
                               jacobian0=jac0)
        assert (fast.converged, fast.reason.split(" (")[0]) == (ref.converged, ref.reason.split(" (")[0])
        assert fast.shots == ref.shots and fast.iterations == ref.iterations
        if ref.converged:
            assert fast.residual <= 1e-10
        np.testing.assert_allclose(fast.v, ref.v, rtol=0, atol=1e-9 * max(1.0, np.max(np.abs(ref.v))))
        assert (fast.jacobian is None) == (ref.jacobian is None)
        if ref.jacobian is not None:
            np.testing.assert_allclose(fast.jacobian, ref.jacobian, rtol=1e-9, atol=1e-12)
        assert (fast.work is None) == (ref.work is None)
        if ref.work is not None:
            # an approximation by construction: Broyden updates on steps near convergence amplify
            # the two loops' rounding differences (LAPACK vs Eigen LU), so only closeness is asked
            np.testing.assert_allclose(fast.work, ref.work, rtol=0, atol=1e-3 * np.max(np.abs(ref.work)))


@pytest.mark.parametrize("kind", ["rigid", "articulated"])
def test_trajectory_on_the_shooting_grid_equals_a_re_simulation(kind):
    """With one sample per step a gait's trajectories come from the converged shots (compiled
    kernel); they must be what simulate_phase integrates from the fixed point."""
    m = ps.load_model(kind)
    sf = POINTS[kind]
    g = ps.evaluate_gait(m, 7.5, sf, library_seeds(m, 7.5, sf)[0], table=False, samples_per_step=1,
                         formulation=LEGACY)
    if hasattr(engine(m).kernel, "newton"):  # else the trajectories were re-simulated anyway
        assert all(p.fixed_point.grid_states is not None for p in g.phases.values())
    for label, p in g.phases.items():
        ref = ps.simulate_phase(m, p.kind, p.q0, p.qd0, p.duration, p.torques,
                                max_step=g.metrics["refined_max_step"].get(label), samples_per_step=1)
        tr = p.trajectory
        assert tr.steps == ref.steps
        np.testing.assert_allclose(tr.t, ref.t, rtol=0, atol=1e-15)
        np.testing.assert_allclose(tr.q, ref.q, rtol=0, atol=1e-11)
        np.testing.assert_allclose(tr.qd, ref.qd, rtol=0, atol=1e-10)
        if p.kind != "flight":
            np.testing.assert_allclose(tr.ground_force, ref.ground_force, rtol=1e-9, atol=1e-8)
            np.testing.assert_allclose(tr.foot_point, ref.foot_point, rtol=0, atol=1e-12)


@pytest.mark.parametrize("kind", ["rigid", "articulated"])
def test_accuracy_control_holds_every_phase_end_state(kind):
    """The accuracy control's promise, checked against an integration 16x finer than the
    finest step it chose: end positions within 1e-9 (m, rad) and end velocities within 1e-9 / T
    (the velocity error that makes 1e-9 of position over the phase), with a 3x allowance for the
    estimate being an estimate."""
    m = ps.load_model(kind)
    sf = POINTS[kind]
    g = ps.evaluate_gait(m, 7.5, sf, library_seeds(m, 7.5, sf)[0], table=False, samples_per_step=1,
                         formulation=LEGACY)
    for label, p in g.phases.items():
        fp = p.fixed_point
        h = g.metrics["refined_max_step"].get(label) or (0.02 if p.kind == "flight" else 0.0025)
        fine = ps.simulate_phase(m, p.kind, p.q0, p.qd0, p.duration, p.torques, max_step=h / 16, samples_per_step=1)
        assert np.max(np.abs(fp.q1 - fine.q[-1])) <= 3e-9, label
        assert np.max(np.abs(fp.qd1 - fine.qd[-1])) * p.duration <= 3e-9, label
