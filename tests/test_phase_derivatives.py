"""Implicit derivatives of a phase's fixed point (``pinospine.phase_derivatives``) against central
differences of re-solved fixed points: an independent method (only the solver and the
integrator are shared, not the derivative code)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import pinned_velocity, random_state

import pinospine as ps
from pinospine import phases
from pinospine.fixed_points import solve_fixed_point
from pinospine.phase_derivatives import fixed_point_derivatives

TORQUES = {"hip_rear": 25.0, "hip_front": -15.0}
STEP = 0.01  # s, the solves' largest step: a fixed step count across the perturbations below
TOL = 1e-13  # the re-solves converge far below the differences' step


def _problem(model, phase, seed):
    """A fixed point reachable by construction: the end of a shot from a random state."""
    rng = np.random.default_rng(seed)
    q, qd = random_state(model, rng, spread=0.3, vscale=1.0)
    q[1] = 0.6 if phase == "flight" else q[1]
    if phase != "flight":
        foot = phase.split("_")[0]
        qd = pinned_velocity(model, q, qd, foot)
        ground = phases.stance_ground_point(model, phase, q)
        st = phases.engine(model).stance[foot]
        # the start with its foot on the ground line z = 0
        q, _ = st.to_thesis(st.S @ q[2:], np.zeros(len(q) - 2), np.array([ground[0], 0.0]))
        qd = pinned_velocity(model, q, qd, foot)
    duration = 0.045
    tr = phases.simulate_phase(model, phase, q, qd, duration, TORQUES, max_step=STEP, samples_per_step=1)
    return q, tr.q[-1].copy(), duration, qd


def _solve(model, phase, q0, q1, duration, torques, guess):
    fp = solve_fixed_point(model, phase, q0, q1, duration, guess=guess, torques=torques, table=False, tol=TOL,
                           max_step=STEP, continuation=False, check_ground=False)
    assert fp.converged, fp.reason
    return fp


def _moved(model, phase, q, k, e):
    """``q`` with its column ``k`` moved by ``e``; in stance an angle, the base following the
    pinned foot."""
    out = q.copy()
    out[k] += e
    if phase != "flight":
        foot = phase.split("_")[0]
        st = phases.engine(model).stance[foot]
        ground = phases.stance_ground_point(model, phase, q)
        out, _ = st.to_thesis(st.S @ out[2:], np.zeros(len(q) - 2), ground)
    return out


@pytest.mark.parametrize("phase", ["flight", "front_stance", "rear_stance"])
def test_fixed_point_derivatives_match_central_differences(model, kernel, phase):
    q0, q1, T, qd = _problem(model, phase, seed=11)
    fp = _solve(model, phase, q0, q1, T, TORQUES, qd)
    d = fixed_point_derivatives(model, fp, q0, q1, TORQUES, max_step=STEP)
    n = model.n
    assert d.d_qd0.shape == (n, 2 * n + 1 + len(model.joints)) == d.d_qd1.shape
    np.testing.assert_allclose(d.qd1, fp.qd1, atol=1e-9)
    cols = []
    eps = 1e-5
    for c, name in enumerate(d.columns):
        if phase != "flight" and name in ("start:x", "start:z", "end:x", "end:z"):
            cols.append(None)  # the base follows the pinned foot: no such perturbation
            continue
        outs = []
        for sgn in (1, -1):
            a, b, t, tq = q0, q1, T, dict(TORQUES)
            if c < n:
                a = _moved(model, phase, q0, c, sgn * eps)
            elif c < 2 * n:
                b = _moved(model, phase, q1, c - n, sgn * eps)
            elif c == 2 * n:
                t = T + sgn * eps * T
            else:
                j = model.joints[c - 2 * n - 1]
                tq[j] = tq.get(j, 0.0) + sgn * eps * 10.0
            f = _solve(model, phase, a, b, t, tq, fp.qd0)
            outs.append(np.concatenate([f.qd0, f.qd1]))
        h = eps * (T if c == 2 * n else 10.0 if c > 2 * n else 1.0)
        cols.append((outs[0] - outs[1]) / (2 * h))
    exact = np.vstack([d.d_qd0, d.d_qd1])
    worst = 0.0
    for c, fd in enumerate(cols):
        if fd is None:
            assert not exact[:, c].any()
            continue
        scale = max(np.abs(fd).max(), 1e-3)
        worst = max(worst, np.abs(exact[:, c] - fd).max() / scale)
        assert np.abs(exact[:, c] - fd).max() <= 1e-6 * scale, (d.columns[c], exact[:, c], fd)
    print(f"{model.kind} {phase}: worst relative difference {worst:.1e}")
    assert worst < 1e-6


def test_fixed_point_derivatives_refuse_bad_input(kernel):
    m = ps.load_model("rigid")
    q0, q1, T, qd = _problem(m, "flight", seed=2)
    fp = _solve(m, "flight", q0, q1, T, TORQUES, qd)
    with pytest.raises(TypeError, match="fp must be a FixedPoint"):
        fixed_point_derivatives(m, "nope", q0, q1)
    with pytest.raises(ValueError, match="q_start"):
        fixed_point_derivatives(m, fp, q0[:-1], q1)
    bad = solve_fixed_point(m, "flight", q0, q1 + 50.0, T, table=False, max_iter=1, continuation=False,
                            check_ground=False)
    assert not bad.converged
    with pytest.raises(ValueError, match="converged"):
        fixed_point_derivatives(m, bad, q0, q1 + 50.0)
