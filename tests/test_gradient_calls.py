"""The stride gradients' compiled pieces against their Python references, through one interface
each (issue 17): ``Kernel.fixed_point_directions`` of the compiled kernel against the Python
kernel's and against :func:`pinospine.phase_derivatives.fixed_point_derivatives` (the thesis
derivatives by every input, a separate assembly) contracted with the same directions; and the
model's ``transition_derivatives`` / kinetic-energy gradient in C++ against their Python paths.
Central differences check each piece elsewhere (test_phase_derivatives,
test_transition_derivatives, test_stride_gradients)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import pinned_velocity, python_paths, random_state
from test_phase_derivatives import STEP, TORQUES, _problem, _solve

from pinospine import phases
from pinospine.derivative_workspace import workspace
from pinospine.kernel import PythonKernel
from pinospine.phase_derivatives import fixed_point_derivatives, torque_matrix
from pinospine.stride_gradients import _ke
from pinospine.transition_derivatives import transition_derivatives


@pytest.mark.parametrize("phase", ["flight", "front_stance", "rear_stance"])
@pytest.mark.parametrize("grid", ["solve", "finer"])
@pytest.mark.parametrize("moving", ["all", "hip", "none"])
def test_fixed_point_directions_agree_across_kernels_and_with_the_thesis_derivatives(model, kernel, phase, grid,
                                                                                  moving):
    from pinospine.kernel.compiled import CompiledKernel

    q0, q1, T, qd = _problem(model, phase, seed=11)
    fp = _solve(model, phase, q0, q1, T, TORQUES, qd)
    eng = phases.engine(model)
    systems = {name: k[0] for name, k in phases.PhaseEngine(model, kernel="python").kernel.systems.items()}
    py, cc = PythonKernel(systems, eng.method), CompiledKernel(systems, eng.method)
    system = eng.systems[phase]
    q0s, _target = system.conditions(q0, q1)
    v0s = system.velocity(fp.qd0)
    tau = eng.system_torque(phase, TORQUES)
    steps = phases.n_steps_for(T, STEP, phase)
    K = steps if grid == "solve" else 2 * steps
    rng = np.random.default_rng(3)
    n, nj, W = model.n, len(model.joints), 7
    # thesis directions of every input of fixed_point_derivatives: start, end, duration, torques
    inputs = rng.normal(size=(2 * n + 1 + nj, W))
    if phase != "flight":
        inputs[[0, 1, n, n + 1]] = 0.0  # a stance's base follows its pinned foot
    # the torques that move: every joint's, one hip's (a stance's in the stride gradients) or none
    # (a flight's); the others' directions zero
    active = {"all": list(range(nj)), "hip": [model.joints.index("hip_front")], "none": []}[moving]
    fixed = [i for i in range(nj) if i not in active]
    inputs[[2 * n + 1 + i for i in fixed]] = 0.0
    if phase == "flight":
        dq0, dtarget = model.cmap.P @ inputs[:n], model.cmap.P @ inputs[n:2 * n]
    else:
        S = system.st.S
        dq0, dtarget = S @ inputs[2:n], S @ inputs[n + 2:2 * n]
    B = torque_matrix(model, phase)[:, active]
    dtorque = inputs[[2 * n + 1 + i for i in active]]
    a = cc.fixed_point_directions(phase, q0s, v0s, tau, T, steps, dq0, dtarget, B, dtorque, inputs[2 * n],
                                  grid_steps=K)
    b = py.fixed_point_directions(phase, q0s, v0s, tau, T, steps, dq0, dtarget, B, dtorque, inputs[2 * n],
                                  grid_steps=K)
    assert a.dQ.shape == (K + 1, len(q0s), W) and a.n_steps == K
    for f in ("Q", "V", "q1", "v1"):
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=1e-12, atol=1e-12)
    for f in ("dQ", "dV", "dq1", "dv1", "dv0"):
        x, y = getattr(a, f), getattr(b, f)
        np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-9 * np.abs(y).max())
    # at the solve's end the configuration moves as the target does
    np.testing.assert_allclose(a.dq1, dtarget, atol=1e-8 * np.abs(dtarget).max())
    if grid == "solve":
        np.testing.assert_allclose(a.dQ[-1], a.dq1, atol=1e-12 * np.abs(a.dq1).max())
    # against the thesis derivatives by every input, contracted with the same directions
    d = fixed_point_derivatives(model, fp, q0, q1, TORQUES, max_step=STEP)
    if phase == "flight":
        qd0 = model.cmap.P_inv @ a.dv0
    else:
        from pinospine.phase_derivatives import _stance_thesis

        qd0 = _stance_thesis(system.st, q0s, v0s, dq0, a.dv0)
    exact = d.d_qd0 @ inputs
    np.testing.assert_allclose(qd0, exact, rtol=1e-8, atol=1e-8 * np.abs(exact).max())


def test_fixed_point_directions_refuse_mismatched_directions(kernel):
    import pinospine as ps
    from pinospine.kernel.compiled import CompiledKernel

    m = ps.load_model("rigid")
    eng = phases.engine(m)
    systems = {name: k[0] for name, k in phases.PhaseEngine(m, kernel="python").kernel.systems.items()}
    cc = CompiledKernel(systems, eng.method)
    n = m.n
    z = np.zeros(n)
    none = np.zeros((n, 0)), np.zeros((0, 3))
    with pytest.raises(ValueError, match="dq0 and dtarget must be"):
        cc.fixed_point_directions("flight", z, z, z, 0.1, 4, np.zeros((n, 3)), np.zeros((n, 2)), *none, np.zeros(3))
    with pytest.raises(ValueError, match="B must be"):
        cc.fixed_point_directions("flight", z, z, z, 0.1, 4, np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 1)),
                                  np.zeros((2, 3)), np.zeros(3))
    py = PythonKernel(systems, eng.method)
    for k in (cc, py):
        with pytest.raises(ValueError, match="grid_steps must be >= 1"):
            k.fixed_point_directions("flight", z, z, z, 0.1, 4, np.zeros((n, 3)), np.zeros((n, 3)), *none, np.zeros(3),
                                     grid_steps=0)
        # no duration: dq1/dv0 = 0, no derivative of a fixed point, in either kernel
        with pytest.raises(ValueError, match="singular"):
            k.fixed_point_directions("flight", z, z, z, 0.0, 4, np.zeros((n, 3)), np.zeros((n, 3)), *none, np.zeros(3))


@pytest.mark.parametrize("foot", ["rear", "front"])
def test_compiled_transition_derivatives_and_energy_gradients_agree_with_the_python_paths(mapped, foot):
    m, py = mapped, python_paths(mapped)
    rng = np.random.default_rng(8)
    ws = workspace(m)
    for _ in range(6):
        q, qd_b = random_state(m, rng, spread=0.6, vscale=1.5)
        qd_b = pinned_velocity(m, q, qd_b, foot)
        _, qd_a = random_state(m, rng, spread=0.6, vscale=1.5)
        a = transition_derivatives(m, q, qd_b, qd_a, foot)
        b = transition_derivatives(py, q, qd_b, qd_a, foot)
        assert a.names == b.names
        for f in ("impulses", "d_q", "d_qd_before", "d_qd_after", "columns", "foot_jacobian",
                  "foot_jacobian_derivatives"):
            x, y = getattr(a, f), getattr(b, f)
            np.testing.assert_allclose(x, y, rtol=1e-10, atol=1e-10 * max(np.abs(y).max(), 1.0), err_msg=f)
        ka, kb = _ke(ws, m.cmap.P, q, qd_a, m._calls), _ke(ws, m.cmap.P, q, qd_a)
        assert ka[0] == pytest.approx(kb[0], rel=1e-13)
        for x, y in zip(ka[1:], kb[1:], strict=True):
            np.testing.assert_allclose(x, y, rtol=1e-11, atol=1e-11 * np.abs(y).max())
    # a non-finite state takes the Python path, which propagates it
    bad = qd_a.copy()
    bad[0] = np.nan
    assert np.isnan(_ke(ws, m.cmap.P, q, bad, m._calls)[0])


def test_compiled_body_offsets_agree_with_the_python_path(model):
    from pinospine.geometry_derivatives import body_offset_jacobians

    if model._calls is None:
        pytest.skip("the compiled kernel is not built (or PINOSPINE_KERNEL=python): no compiled calls")
    py = python_paths(model)
    rng = np.random.default_rng(4)
    for _ in range(6):
        q, _ = random_state(model, rng, spread=0.8)
        a, b = body_offset_jacobians(model, q[2:]), body_offset_jacobians(py, q[2:])
        for x, y in ((a[0], b[0]), (a[1], b[1])):
            np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12)
        for foot in ("rear", "front"):
            np.testing.assert_allclose(a[2][foot], b[2][foot], rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(a[3][foot], b[3][foot], rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError):  # the Python path's own refusal of a wrong length
        body_offset_jacobians(model, np.zeros(2))


@pytest.mark.parametrize("kind", ["rigid", "articulated"])
@pytest.mark.parametrize("samples_per_step", [1, 3])
def test_stride_gradients_agree_with_their_python_paths(kind, samples_per_step):
    """The whole chain with the compiled model calls (transition chain, energies, body offsets)
    against the same chain on their Python paths, at a study gait (the kernel, shared, is
    compared above)."""
    from test_stride_gradients import _study_gaits

    import pinospine as ps
    from pinospine.stride_gradients import stride_gradients

    m = ps.load_model(kind)
    if m._calls is None:
        pytest.skip("the compiled kernel is not built (or PINOSPINE_KERNEL=python): no compiled calls")
    speed, sf, x = next(_study_gaits(kind))
    g = ps.evaluate_gait(m, speed, sf, x, table=False, samples_per_step=samples_per_step)
    a = stride_gradients(m, g)
    b = stride_gradients(python_paths(m), g)
    assert a.keys() == b.keys()
    for k in a:
        scale = max(np.abs(b[k]).max(), 1.0)
        np.testing.assert_allclose(a[k], b[k], rtol=1e-9, atol=1e-9 * scale, err_msg=k)


@pytest.mark.parametrize("phase", ["front_stance", "rear_stance"])
def test_point_velocity_directions_agree_with_the_frame_derivatives(model, kernel, phase):
    """Both kernels' base-point velocity derivatives (joint velocity derivatives in the joint's
    axes) against ``_stance_thesis`` (frame velocity derivatives in world axes, a separate
    derivation), and against central differences of the point's velocity."""
    from conftest import system_state

    from pinospine.kernel.compiled import CompiledKernel
    from pinospine.phase_derivatives import _stance_thesis

    eng = phases.engine(model)
    systems = {name: k[0] for name, k in phases.PhaseEngine(model, kernel="python").kernel.systems.items()}
    py, cc = PythonKernel(systems, eng.method), CompiledKernel(systems, eng.method)
    st = eng.stance[phase.split("_")[0]]
    point = eng.sample_points[phase][0]
    rng = np.random.default_rng(12)
    for _ in range(4):
        q, v = system_state(model, eng, phase, rng, spread=0.6, vscale=1.5)
        W = 5
        dq, dv = rng.normal(size=(len(q), W)), rng.normal(size=(len(q), W))
        ref = _stance_thesis(st, q, v, dq, dv)[:2]
        for k in (py, cc):
            got = k.point_velocity_directions(phase, q, v, point, dq, dv)
            np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-10 * np.abs(ref).max())
        eps = 1e-6
        tau = np.zeros(len(q))
        plus = py.samples(phase, (q + eps * dq[:, 0])[None], (v + eps * dv[:, 0])[None], tau, point[None])[1]
        minus = py.samples(phase, (q - eps * dq[:, 0])[None], (v - eps * dv[:, 0])[None], tau, point[None])[1]
        fd = ((plus - minus) / (2 * eps))[0][[0, 2]]
        np.testing.assert_allclose(ref[:, 0], fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


@pytest.mark.parametrize("phase", ["front_stance", "rear_stance", "flight"])
def test_momentum_rate_directions_agree_across_kernels_and_with_central_differences(model, kernel, phase):
    """Both kernels' derivative of the centroidal momentum rate (ABA and centroidal-dynamics
    derivatives) against central differences of Pinocchio's momentum time variation at ABA's
    accelerations (no derivative code)."""
    import pinocchio as pin
    from conftest import system_state

    from pinospine.kernel.compiled import CompiledKernel

    eng = phases.engine(model)
    systems = {name: k[0] for name, k in phases.PhaseEngine(model, kernel="python").kernel.systems.items()}
    py, cc = PythonKernel(systems, eng.method), CompiledKernel(systems, eng.method)
    mdl = systems[phase]
    data = mdl.createData()
    tau = eng.system_torque(phase, {"hip_rear": 20.0, "hip_front": -12.0})
    rng = np.random.default_rng(6)

    def rate(q, v, t):
        a = pin.aba(mdl, data, q, v, t)
        return np.array(pin.computeCentroidalMomentumTimeVariation(mdl, data, q, v, a).linear)[[0, 2]]

    for _ in range(3):
        q, v = system_state(model, eng, phase, rng, spread=0.6, vscale=1.5)
        W = 4
        dq, dv, dtau = (rng.normal(size=(len(q), W)) for _ in range(3))
        a = cc.momentum_rate_directions(phase, q, v, tau, dq, dv, dtau)
        b = py.momentum_rate_directions(phase, q, v, tau, dq, dv, dtau)
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10 * np.abs(b).max())
        eps = 1e-6
        fd = (rate(q + eps * dq[:, 0], v + eps * dv[:, 0], tau + eps * dtau[:, 0])
              - rate(q - eps * dq[:, 0], v - eps * dv[:, 0], tau - eps * dtau[:, 0])) / (2 * eps)
        np.testing.assert_allclose(b[:, 0], fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


@pytest.mark.parametrize("foot", ["rear", "front", None])
def test_compiled_transition_terms_agree_with_the_python_path(mapped, foot):
    """Everything the gradients read at a transition, in one C++ call, against the Python path
    (the twin's own columns: the dissertation mapping's stance joint columns differ from the
    mid-flight ones)."""
    from pinospine.stride_gradients import _transition_terms

    m, py = mapped, python_paths(mapped)
    assert py._calls is None and py._stance_joint_columns is m._stance_joint_columns
    rng = np.random.default_rng(9)
    ws = workspace(m)
    W = 6
    for _ in range(4):
        q, qd_b = random_state(m, rng, spread=0.6, vscale=1.5)
        if foot is not None:
            qd_b = pinned_velocity(m, q, qd_b, foot)
        _, qd_a = random_state(m, rng, spread=0.6, vscale=1.5)
        dq, dqb, dqa = (rng.normal(size=(m.n, W)) for _ in range(3))
        a = _transition_terms(m, ws, q, qd_b, qd_a, foot, dq, dqb, dqa)
        b = _transition_terms(py, ws, q, qd_b, qd_a, foot, dq, dqb, dqa)
        assert len(a) == len(b) == 9
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            if y is None:
                assert x is None and foot is None, i
                continue
            y = np.asarray(y, dtype=float)
            np.testing.assert_allclose(x, y, rtol=1e-10, atol=1e-10 * max(np.abs(y).max(), 1.0), err_msg=str(i))


def test_the_direction_calls_refuse_mismatched_shapes(kernel):
    """The compiled direction calls name what they expected (the stride gradients never pass
    these; a script calling the kernel directly might)."""
    import pinospine as ps
    from pinospine.kernel.compiled import CompiledKernel

    m = ps.load_model("rigid")
    eng = phases.engine(m)
    systems = {name: k[0] for name, k in phases.PhaseEngine(m, kernel="python").kernel.systems.items()}
    cc = CompiledKernel(systems, eng.method)
    phase = "front_stance"
    n = systems[phase].nv
    z, point = np.zeros(n), eng.sample_points[phase][0]
    with pytest.raises(ValueError, match="dq and dv must both be n x W"):
        cc.point_velocity_directions(phase, z, z, point, np.zeros((n, 3)), np.zeros((n, 2)))
    with pytest.raises(ValueError, match="point must be one row"):
        cc.systems[phase].point_velocity_directions(z, z, np.zeros((2, 4)), np.zeros((n, 3)), np.zeros((n, 3)))
    with pytest.raises(ValueError, match="dq, dv and dtau must all be n x W"):
        cc.momentum_rate_directions(phase, z, z, z, np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n - 1, 3)))
    with pytest.raises(ValueError, match="v must have"):
        cc.momentum_rate_directions(phase, z, z[:-1], z, np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)))
