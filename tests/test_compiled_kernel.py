"""The compiled kernel agrees with the pure-Python reference kernel on the project's own
systems (flight model, both stance trees, both models) and through the whole gait."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import pinned_velocity, random_state, system_state

import pinospine as ps
from pinospine import phases
from pinospine.kernel import PythonKernel


@pytest.fixture()
def kernels(model, kernel):
    from pinospine.kernel.compiled import CompiledKernel

    eng = phases.PhaseEngine(model, kernel="python")
    systems = {name: k[0] for name, k in eng.kernel.systems.items()}
    return eng, PythonKernel(systems, eng.method), CompiledKernel(systems, eng.method)


@pytest.mark.parametrize("phase", ["flight", "front_stance", "rear_stance"])
def test_shots_agree(model, kernels, phase):
    eng, py, cc = kernels
    q0, v0 = system_state(model, eng, phase, np.random.default_rng(41))
    tau = eng.system_torque(phase, {"hip_rear": 30.0, "knee_front": -10.0})
    for steps in (4, 17):
        a = py.shoot(phase, q0, v0, tau, 0.08, steps, True)
        b = cc.shoot(phase, q0, v0, tau, 0.08, steps, True)
        for x, y in ((a.q1, b.q1), (a.v1, b.v1), (a.dq1_dv0, b.dq1_dv0), (a.dv1_dv0, b.dv1_dv0)):
            np.testing.assert_allclose(y, x, rtol=1e-12, atol=1e-12)
        plain = cc.shoot(phase, q0, v0, tau, 0.08, steps, False)
        np.testing.assert_array_equal(plain.q1, b.q1)  # same trajectory with or without sensitivities
        assert plain.dq1_dv0 is None
    t1, Q1, V1 = py.trajectory(phase, q0, v0, tau, 0.08, 9)
    t2, Q2, V2 = cc.trajectory(phase, q0, v0, tau, 0.08, 9)
    np.testing.assert_allclose(t2, t1, atol=1e-15)
    np.testing.assert_allclose(Q2, Q1, atol=1e-12)
    np.testing.assert_allclose(V2, V1, atol=1e-11)


def test_gait_identical_with_either_kernel(model, kernel, monkeypatch):
    speed, sf = (7.5, 1.5) if model.kind == "rigid" else (7.5, 3.0)
    x = ps.default_seed(model, speed, sf)
    results = {}
    for choice in ("python", "compiled"):
        monkeypatch.setitem(phases._ENGINES, model, phases.PhaseEngine(model, kernel=choice))
        results[choice] = ps.evaluate_gait(model, speed, sf, x, table=False)
    a, b = results["python"], results["compiled"]
    assert type(phases._ENGINES[model].kernel).__name__ == "CompiledKernel"
    assert a.cost_of_transport == pytest.approx(b.cost_of_transport, rel=1e-9)
    for label in a.phases:
        np.testing.assert_allclose(b.phases[label].qd0, a.phases[label].qd0, atol=1e-8)


@pytest.mark.parametrize("phase", ["flight", "front_stance", "rear_stance"])
def test_samples_agree(model, kernels, phase):
    """Points, point velocities and the ankle force along states: one C++ loop against the Python
    loop of the same Pinocchio calls (the flight model's composite root is three joints in C++:
    joint indices are mapped by name)."""
    eng, py, cc = kernels
    eng_c = phases.PhaseEngine(model, kernel="python")
    pts = eng_c.sample_points[phase]
    rng = np.random.default_rng(43)
    Q, V = [], []
    for _ in range(7):
        q, qd = random_state(model, rng, spread=0.4, vscale=1.0)
        if phase == "flight":
            Q.append(model.cmap.to_pin(q)), V.append(model.cmap.to_pin(qd))
        else:
            foot = phase.split("_")[0]
            qt, vt = eng.stance[foot].to_tree(q, pinned_velocity(model, q, qd, foot))
            Q.append(qt), V.append(vt)
    Q, V = np.array(Q), np.array(V)
    tau = eng.system_torque(phase, {"hip_rear": 30.0, "knee_front": -10.0})
    for force_joint in ((-1, 1) if phase != "flight" else (-1,)):
        a = py.samples(phase, Q, V, tau, pts, force_joint)
        b = cc.samples(phase, Q, V, tau, pts, force_joint)
        for x, y in zip(a, b, strict=True):
            if x is None:
                assert y is None
                continue
            np.testing.assert_allclose(y, x, rtol=1e-12, atol=1e-11)
    with pytest.raises(ValueError, match="points"):
        cc.samples(phase, Q, V, tau, pts[:, :3])
    bad = pts.copy()
    bad[0, 0] = 99
    with pytest.raises((ValueError, IndexError)):
        cc.samples(phase, Q, V, tau, bad)


def test_samples_pass_non_finite_states_through(model, kernels):
    """A diverged solve's last iterate is reported, not rejected: non-finite rows give non-finite
    outputs in both kernels, the finite rows their values."""
    eng, py, cc = kernels
    pts = eng.sample_points["rear_stance"]
    q, qd = random_state(model, np.random.default_rng(44), spread=0.3, vscale=1.0)
    qt, vt = eng.stance["rear"].to_tree(q, pinned_velocity(model, q, qd, "rear"))
    Q, V = np.array([qt, qt]), np.array([vt, np.full_like(vt, np.nan)])
    tau = eng.system_torque("rear_stance", {})
    for k in (py, cc):
        P, Pd, F = k.samples("rear_stance", Q, V, tau, pts, 1)
        assert np.all(np.isfinite(P[0])) and np.all(np.isfinite(Pd[0])) and np.all(np.isfinite(F[0]))
        assert not np.all(np.isfinite(Pd[1])) and not np.all(np.isfinite(F[1]))


def test_jumps_agree_with_the_model(model, kernels, monkeypatch):
    """A stride's jumps from one C++ call (``kernel.jumps``) against the model's own per-jump
    Pinocchio pass (``QuadrupedModel._jump``, the reference): impulses, mid-flight momentum
    change, stance-foot velocities, kinetic-energy change and work by impulse, for random
    jumps at every foot and mid-flight, and for a real gait's five transitions."""
    from pinospine import transitions

    eng, _py, cc = kernels
    rng = np.random.default_rng(45)
    rows = []
    for foot in ("rear", "front", None, "front", None, "rear"):
        q, qd_b = random_state(model, rng, spread=0.4, vscale=1.5)
        qd_a = rng.normal(0.0, 1.5, model.n)
        if foot is not None:
            qd_a = pinned_velocity(model, q, qd_a, foot)
        rows.append((q, qd_b, qd_a, foot))
    x = ps.default_seed(model, 7.5, 1.5 if model.kind == "rigid" else 3.0)
    g = ps.evaluate_gait(model, 7.5, 1.5 if model.kind == "rigid" else 3.0, x, table=False)
    assert g.complete
    rows += [(t.q, t.qd_before, t.qd_after, t.foot) for t in g.transitions.values()]

    engines = {}
    for choice in ("python", "compiled"):
        engines[choice] = phases.PhaseEngine(model, kernel=choice)
    monkeypatch.setitem(phases._ENGINES, model, engines["python"])
    py = transitions.stride_jumps(model, rows)
    monkeypatch.setitem(phases._ENGINES, model, engines["compiled"])
    out = transitions.stride_jumps(model, rows)
    # the reference: the model's own per-jump Pinocchio pass and the impulses' works
    ref = []
    for q, qd_b, qd_a, foot in rows:
        jump = model._jump(q, qd_b, qd_a, foot)
        ref.append((jump.impulses, jump.kinetic_after - jump.kinetic_before,
                    transitions.impulse_work(model, jump, qd_b, qd_a, foot), jump.foot_before, jump.foot_after))
    for (_q, _qd_b, _qd_a, foot), a, b, c in zip(rows, ref, out, py, strict=True):
        _compare_jump(model, foot, a, b)  # compiled kernel against the reference
        _compare_jump(model, foot, a, c)  # Python kernel against the reference
    # bad input names what was expected
    k = engines["compiled"].kernel
    Q = np.array([r[0] for r in rows[:2]])
    P, JC = model._P, np.array(model.cmap.joint_columns)
    pts = engines["compiled"].sample_points["flight"]
    with pytest.raises(ValueError, match="foot"):
        k.jumps("flight", Q, Q, Q, [0, 5], P, JC, pts)
    with pytest.raises(ValueError, match="JC"):
        k.jumps("flight", Q, Q, Q, [0, 1], P, JC[:, :-1], pts)


def test_com_and_points_agree(model, kernels):
    """A stride's waypoint geometry in one call: centre of mass and feet from both kernels against
    the model's public ``com`` and ``feet`` (the Python model's own Pinocchio calls)."""
    eng, py, cc = kernels
    rng = np.random.default_rng(46)
    qs = [random_state(model, rng, spread=0.5)[0] for _ in range(5)]
    Q = np.array([model.cmap.to_pin(q) for q in qs])
    pts = phases.PhaseEngine(model, kernel="python").sample_points["flight"]
    for k in (py, cc):
        C, P = k.com_and_points("flight", Q, pts)
        for i, q in enumerate(qs):
            np.testing.assert_allclose(C[i, [0, 2]], model.com(q), atol=1e-14)
            feet = model.feet(q)
            np.testing.assert_allclose(P[i, [0, 2]], feet["rear"], atol=1e-14)
            np.testing.assert_allclose(P[i, [3, 5]], feet["front"], atol=1e-14)
    with pytest.raises(ValueError, match="points"):
        cc.com_and_points("flight", Q, pts[:, :3])
    with pytest.raises(ValueError, match="nq"):
        cc.com_and_points("flight", Q[:, :-1], pts)


def _compare_jump(model, foot, a, b):
    ia, dke_a, wa, vba, vaa = a
    ib, dke_b, wb, vbb, vab = b
    scale = max(1.0, max(abs(v) for v in ia.joints.values()))
    for j in model.joints:
        assert ib.joints[j] == pytest.approx(ia.joints[j], abs=1e-11 * scale)
        assert wb[j] == pytest.approx(wa[j], abs=1e-10 * max(1.0, abs(dke_a)))
    assert dke_b == pytest.approx(dke_a, rel=1e-12, abs=1e-10)
    if foot is not None or np.max(np.abs(ia.momentum_residual)) < 1e-6:  # a jump the impulses produce:
        assert sum(wb.values()) == pytest.approx(dke_b, rel=1e-7, abs=1e-6)  # their works sum to its energy
    np.testing.assert_allclose(ib.momentum_residual, ia.momentum_residual, atol=1e-10)
    if foot is None:
        assert ib.force is None and ib.ankle is None and vbb is None and vab is None
    else:
        np.testing.assert_allclose(ib.force, ia.force, rtol=1e-11, atol=1e-11 * scale)
        assert ib.ankle == pytest.approx(ia.ankle, abs=1e-11 * scale)
        np.testing.assert_allclose(vbb, vba, atol=1e-12)
        np.testing.assert_allclose(vab, vaa, atol=1e-12)
        assert wb["foot_force"] == pytest.approx(wa["foot_force"], abs=1e-10 * max(1.0, abs(dke_a)))
