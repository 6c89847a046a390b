"""Shared fixtures: the two built-in models and random states in thesis coordinates."""

from __future__ import annotations

import copy

import numpy as np
import pytest

import pinospine as ps

MODELS = ("rigid", "articulated")


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", default=False, help="also run tests marked slow")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--runslow"):
        return
    skip = pytest.mark.skip(reason="slow: run with --runslow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(params=MODELS)
def model(request):
    return ps.load_model(request.param)


def random_state(m, rng, spread=0.6, vscale=2.0):
    """A random configuration (torso up in the air) and velocity in thesis coordinates."""
    q = np.empty(m.n)
    q[0] = rng.uniform(-1, 1)
    q[1] = rng.uniform(0.5, 1.0)
    q[2:] = rng.uniform(-spread, spread, m.n - 2)
    qd = rng.normal(0.0, vscale, m.n)
    return q, qd


@pytest.fixture(params=["physical", "dissertation"])
def mapped(model, request):
    """Each built-in model under each torque mapping, with its compiled calls (skipped without
    them: the comparisons of the compiled calls with their Python paths)."""
    from pinospine.models import with_torque_mapping

    m = with_torque_mapping(model, request.param)
    if m._calls is None:
        pytest.skip("the compiled kernel is not built (or PINOSPINE_KERNEL=python): no compiled calls")
    return m


def python_paths(m):
    """A copy of model ``m`` whose public calls take their Python paths (no compiled calls:
    ``pinospine.model_fast_paths.init_compiled_calls``), with its own work data and buffers."""
    twin = copy.copy(m)
    twin._calls = None
    twin.pin_data = m.pin_model.createData()
    twin._buf = tuple(np.empty(m.n + 1) for _ in range(3))
    twin._bufn = tuple(b[:m.n] for b in twin._buf)
    if m.physical_model is m:  # a physical model is its own physical variant: so is the twin
        twin.physical_model = twin
    return twin


def pinned_velocity(m, q, qd, foot):
    """Project ``qd`` onto the velocities that keep ``foot`` at rest."""
    J = m.foot_jacobian(q, foot)
    return qd - np.linalg.pinv(J) @ (J @ qd)


def system_state(m, eng, phase, rng, spread=0.4, vscale=1.0):
    """A random state of ``phase``'s system (its own coordinates): the flight model's, or a
    stance tree's with the foot at rest."""
    q, qd = random_state(m, rng, spread=spread, vscale=vscale)
    if phase == "flight":
        return m.cmap.to_pin(q), m.cmap.to_pin(qd)
    foot = phase.split("_")[0]
    return eng.stance[foot].to_tree(q, pinned_velocity(m, q, qd, foot))


@pytest.fixture(scope="session")
def kernel():
    """The compiled kernel module, or skip (fail when PINOSPINE_REQUIRE_KERNEL=1)."""
    import os

    from pinospine.kernel import _loader as _compiled

    mod = _compiled.load()
    if mod is None:
        if os.environ.get("PINOSPINE_REQUIRE_KERNEL") == "1":
            pytest.fail(f"compiled kernel required but unavailable: {_compiled.reason()}")
        pytest.skip(f"compiled kernel unavailable: {_compiled.reason()}")
    return mod
