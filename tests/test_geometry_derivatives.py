"""Derivatives of the stride's geometry (``pinospine.geometry_derivatives``) against central
differences of ``geometry.stride_geometry`` itself (the function they differentiate), at the
built-in seeds of both models, mean-speed and free timing."""

from __future__ import annotations

import numpy as np
import pytest

import pinospine as ps
from pinospine.cycle import WAYPOINTS
from pinospine.decision import split
from pinospine.geometry import stride_geometry
from pinospine.geometry_derivatives import geometry_derivatives


def _flat(geo):
    out = [geo.configs[w] for w in WAYPOINTS]
    out += [np.array([geo.durations[p] for p in WAYPOINTS]), np.array([geo.phase_speeds[p] for p in WAYPOINTS]),
            np.array([geo.apex_height, geo.foot_rear])]
    return np.concatenate(out)


@pytest.mark.parametrize("timing", ["mean_speed", "free"])
def test_geometry_derivatives_match_central_differences(model, timing):
    speed, sf = (7.5, 1.5) if model.kind == "rigid" else (7.5, 3.0)
    x = ps.default_seed(model, speed, sf, timing=timing)
    d = split(model, x, timing)
    na = model.n - 2
    u0 = np.concatenate([d.angles[w] for w in WAYPOINTS] + [[d.foot_front]] + ([list(d.timing)] if d.timing else []))

    def geo(u):
        angles = {w: u[i * na:(i + 1) * na] for i, w in enumerate(WAYPOINTS)}
        tm = tuple(u[5 * na + 1:]) if d.timing else None
        return stride_geometry(model, speed, sf, angles, float(u[5 * na]), tm)

    g0 = geo(u0)
    assert not g0.violations
    gd = geometry_derivatives(model, speed, sf, d.angles, d.foot_front, d.timing)
    assert len(gd.inputs) == len(u0)
    exact = np.concatenate([gd.configs[w] for w in WAYPOINTS]
                           + [np.array([gd.durations[p] for p in WAYPOINTS]),
                              np.array([gd.phase_speeds[p] for p in WAYPOINTS]),
                              np.array([gd.apex_height, gd.foot_rear])])
    eps = 1e-6
    fd = np.empty_like(exact)
    for k in range(len(u0)):
        e = np.zeros_like(u0)
        e[k] = eps
        fd[:, k] = (_flat(geo(u0 + e)) - _flat(geo(u0 - e))) / (2 * eps)
    scale = np.maximum(np.abs(fd).max(axis=1, keepdims=True), 1e-2)  # constant rows: differences are noise
    worst = (np.abs(exact - fd) / scale).max()
    print(f"{model.kind} {timing}: worst {worst:.1e}")
    assert worst < 1e-6


def test_a_wider_derivative_carries_zero_columns_beyond_the_inputs(model):
    speed, sf = (7.5, 1.5) if model.kind == "rigid" else (7.5, 3.0)
    d = split(model, ps.default_seed(model, speed, sf, timing="free"), "free")
    narrow = geometry_derivatives(model, speed, sf, d.angles, d.foot_front, d.timing)
    nu = len(narrow.inputs)
    wide = geometry_derivatives(model, speed, sf, d.angles, d.foot_front, d.timing, width=nu + 3)
    for w in WAYPOINTS:
        np.testing.assert_array_equal(wide.configs[w][:, :nu], narrow.configs[w])
        assert not wide.configs[w][:, nu:].any()
        np.testing.assert_array_equal(wide.durations[w][:nu], narrow.durations[w])
        assert not wide.durations[w][nu:].any() and not wide.phase_speeds[w][nu:].any()
    assert wide.apex_height.shape == wide.foot_rear.shape == (nu + 3,)
    for bad in (nu - 1, 2.5, "wide"):
        with pytest.raises(ValueError, match="width must be an int"):
            geometry_derivatives(model, speed, sf, d.angles, d.foot_front, d.timing, width=bad)
