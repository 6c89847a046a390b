"""The kernels' full derivatives of a shot (``kernel.flow``): against central differences of the
plain shot (an independent method: only the integrator is shared), between the Python and the
compiled kernel, and on the shooting grid."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import system_state

from pinospine import phases
from pinospine.kernel import PythonKernel


def _setup(model, phase, seed=7):
    from pinospine.kernel.compiled import CompiledKernel

    eng = phases.PhaseEngine(model, kernel="python")
    systems = {name: k[0] for name, k in eng.kernel.systems.items()}
    q0, v0 = system_state(model, eng, phase, np.random.default_rng(seed))
    tau = eng.system_torque(phase, {"hip_rear": 30.0, "knee_front": -10.0, "hip_front": 12.0})
    return PythonKernel(systems, eng.method), CompiledKernel(systems, eng.method), q0, v0, tau


def _central(kern, phase, q0, v0, tau, duration, steps, eps=1e-4):
    """d[q1; v1]/d[q0, v0, tau, h] by central differences of the plain shot."""
    n = len(q0)
    p0 = np.concatenate([q0, v0, tau, [duration / steps]])
    cols = []
    for j in range(len(p0)):
        e = np.zeros_like(p0)
        scale = max(1.0, abs(p0[j])) if j < 3 * n else p0[j]
        e[j] = eps * scale
        out = []
        for p in (p0 + e, p0 - e):
            s = kern.shoot(phase, p[:n], p[n:2 * n], p[2 * n:3 * n], p[-1] * steps, steps, False)
            out.append(np.concatenate([s.q1, s.v1]))
        cols.append((out[0] - out[1]) / (2 * e[j]))
    return np.array(cols).T


@pytest.mark.parametrize("phase", ["flight", "front_stance", "rear_stance"])
def test_flow_matches_central_differences_and_the_other_kernel(model, kernel, phase):
    py, cc, q0, v0, tau = _setup(model, phase)
    duration, steps = 0.06, 6
    a = py.flow(phase, q0, v0, tau, duration, steps)
    b = cc.flow(phase, q0, v0, tau, duration, steps)
    n = len(q0)
    assert a.D.shape == (2 * n, 3 * n + 1)
    # the end state is the plain shot's, bit for bit in C++
    plain = cc.shoot(phase, q0, v0, tau, duration, steps, False)
    np.testing.assert_array_equal(b.q1, plain.q1)
    np.testing.assert_array_equal(b.v1, plain.v1)
    # the velocity block is the sensitivities the Newton solves already use
    sens = cc.shoot(phase, q0, v0, tau, duration, steps, True)
    np.testing.assert_allclose(b.d_state[:n, n:], sens.dq1_dv0, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(b.d_state[n:, n:], sens.dv1_dv0, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(b.D, a.D, rtol=1e-10, atol=1e-10)
    fd = _central(cc, phase, q0, v0, tau, duration, steps)
    scale = np.abs(fd).max(axis=0, keepdims=True) + 1e-3
    err = np.abs(b.D - fd) / scale
    assert err.max() < 1e-6, f"worst column {np.unravel_index(err.argmax(), err.shape)}: {err.max():.2e}"
    # the duration derivative at fixed steps is the h column over n_steps
    np.testing.assert_allclose(b.d_duration, b.D[:, -1] / steps)


def test_flow_on_the_grid(model, kernel):
    py, cc, q0, v0, tau = _setup(model, "flight", seed=3)
    duration, steps = 0.05, 5
    f = cc.flow("flight", q0, v0, tau, duration, steps, grid=True)
    g = py.flow("flight", q0, v0, tau, duration, steps, grid=True)
    t, Q, V = cc.trajectory("flight", q0, v0, tau, duration, steps)
    np.testing.assert_array_equal(f.Q, Q)
    np.testing.assert_array_equal(f.V, V)
    np.testing.assert_allclose(f.G, g.G, rtol=1e-10, atol=1e-10)
    n = len(q0)
    np.testing.assert_array_equal(f.G[-1], f.D)
    assert np.array_equal(f.G[0][:, : 2 * n], np.eye(2 * n)) and not f.G[0][:, 2 * n:].any()
    # grid point j is the end of a j-step shot with the same step h
    for j in (1, 3):
        part = cc.flow("flight", q0, v0, tau, duration * j / steps, j)
        np.testing.assert_allclose(f.G[j], part.D, rtol=1e-10, atol=1e-10)


def test_flow_rejects_bad_input(kernel):
    import pinospine as ps

    _py, cc, q0, v0, tau = _setup(ps.load_model("rigid"), "flight")
    with pytest.raises(ValueError, match="n_steps"):
        cc.flow("flight", q0, v0, tau, 0.05, 0)
    with pytest.raises(ValueError, match="q0 must have"):
        cc.flow("flight", q0[:-1], v0, tau, 0.05, 3)
