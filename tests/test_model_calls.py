"""The public model API's compiled calls (``pinospine._kernel.ModelCalls``, issue 17) against
its Python paths, through the same public methods: the same answers to rounding at random
states of both models and both torque mappings, any array-like accepted as before, and every
bad input still refused by the Python path's own error."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import pinned_velocity, python_paths, random_state

import pinospine as ps
from pinospine.models import with_torque_mapping


def _close(a, b, scale=1.0):
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * scale)


def test_compiled_calls_agree_with_the_python_paths(mapped):
    m, py = mapped, python_paths(mapped)
    rng = np.random.default_rng(21)
    torques = {"hip_rear": 12.0, "knee_rear": -3.0, "hip_front": -7.5, "knee_front": 2.0}
    for _ in range(12):
        q, qd = random_state(m, rng, spread=1.0)
        _close(m.mass_matrix(q), py.mass_matrix(q))
        _close(m.flight_acceleration(q, qd), py.flight_acceleration(q, qd), 10.0)
        _close(m.flight_acceleration(q, qd, torques), py.flight_acceleration(q, qd, torques), 10.0)
        _close(m.com(q), py.com(q))
        assert m.kinetic_energy(q, qd) == pytest.approx(py.kinetic_energy(q, qd), rel=1e-13)
        for f, p in m.feet(q).items():
            _close(p, py.feet(q)[f])
        for foot in ps.FEET:
            s = pinned_velocity(m, q, qd, foot)
            (a, fa), (b, fb) = m.stance_acceleration(q, s, foot, torques), py.stance_acceleration(q, s, foot, torques)
            _close(a, b, 100.0)
            _close(fa, fb, 1e3)
            qd_a = qd + rng.normal(0.0, 0.5, m.n)
            ia, ib = m.transition_impulses(q, qd, qd_a, foot), py.transition_impulses(q, qd, qd_a, foot)
            for j in m.joints:
                assert ia.joints[j] == pytest.approx(ib.joints[j], rel=1e-11, abs=1e-11)
            _close(ia.force, ib.force, 100.0)
            assert ia.ankle == pytest.approx(ib.ankle, rel=1e-11, abs=1e-11)
            np.testing.assert_array_equal(ia.momentum_residual, np.zeros(3))
        qd_a = qd + rng.normal(0.0, 0.5, m.n)
        ia = m.transition_impulses(q, qd, qd_a, None, tolerance=math.inf)
        ib = py.transition_impulses(q, qd, qd_a, None, tolerance=math.inf)
        for j in m.joints:
            assert ia.joints[j] == pytest.approx(ib.joints[j], rel=1e-12, abs=1e-12)
        _close(ia.momentum_residual, ib.momentum_residual, 10.0)
        assert ia.force is None and ia.ankle is None


def test_the_two_mappings_keep_their_own_compiled_columns(model):
    """The dissertation variant (a shallow copy of the model) has its own compiled calls: its
    stance transitions use its joint columns, not the physical model's."""
    dis = with_torque_mapping(model, "dissertation")
    if model._calls is None:
        pytest.skip("no compiled calls")
    assert dis._calls is not model._calls
    q, qd = random_state(model, np.random.default_rng(4))
    a = model.transition_impulses(q, qd, qd + 0.3, "rear")
    b = dis.transition_impulses(q, qd, qd + 0.3, "rear")
    c = python_paths(dis).transition_impulses(q, qd, qd + 0.3, "rear")
    assert a.joints != b.joints
    for j in model.joints:
        assert b.joints[j] == pytest.approx(c.joints[j], rel=1e-11, abs=1e-11)


def test_array_likes_and_refusals_take_the_python_path(mapped):
    """Lists, tuples and integer arrays give the float array's values; a misused stance velocity
    and an impossible mid-flight jump raise the Python path's errors."""
    m = mapped
    q, qd = random_state(m, np.random.default_rng(6))
    _close(m.mass_matrix(list(q)), m.mass_matrix(q))
    _close(m.com(tuple(q)), m.com(q))
    qi = np.arange(m.n)
    _close(m.feet(qi)["front"], m.feet(qi.astype(float))["front"])
    with pytest.raises(ps.PinospineError, match="moves the pinned front foot"):
        m.stance_acceleration(q, qd + 1.0, "front")
    with pytest.raises(ps.ImpulseError, match="joint impulses alone cannot produce"):
        m.transition_impulses(q, qd, qd + 1.0, None)
    with pytest.raises(ps.PinospineError, match=r"^q must have shape"):
        m.com(np.zeros(m.n - 1))
    with pytest.raises(ps.PinospineError, match="^qd must be finite"):
        m.kinetic_energy(q, np.full(m.n, np.nan))


def test_a_model_pickles_and_its_copy_rebuilds_its_own_calls(model):
    """The compiled calls are not pickled: an unpickled (or copied) model rebuilds them from its
    own state, so a worker process gets the same answers (and a variant keeps its own columns)."""
    import pickle

    q, qd = random_state(model, np.random.default_rng(12))
    for m in (model, with_torque_mapping(model, "dissertation")):
        back = pickle.loads(pickle.dumps(m))
        assert (back._calls is None) == (m._calls is None) and (m._calls is None or back._calls is not m._calls)
        np.testing.assert_array_equal(back.mass_matrix(q), m.mass_matrix(q))
        a, b = back.transition_impulses(q, qd, qd + 0.2, "front"), m.transition_impulses(q, qd, qd + 0.2, "front")
        assert a.joints == b.joints and a.ankle == b.ankle


def test_a_bad_torque_with_a_bad_vector_raises_the_python_paths_first_error(mapped):
    """With the compiled calls a bad torque and a bad vector together still raise the vector's
    error first, as the Python path checks them (q, qd, then the torques)."""
    m, py = mapped, python_paths(mapped)
    q, qd = random_state(m, np.random.default_rng(3))
    bad = {"elbow": 1.0}
    for f in (lambda mm: mm.flight_acceleration(np.zeros(m.n - 1), qd, bad),
              lambda mm: mm.stance_acceleration(q, np.full(m.n, np.nan), "rear", bad),
              lambda mm: mm.flight_acceleration(q, qd, bad)):
        with pytest.raises(ps.PinospineError) as a:
            f(m)
        with pytest.raises(ps.PinospineError) as b:
            f(py)
        assert str(a.value) == str(b.value)
