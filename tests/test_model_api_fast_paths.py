"""The public model API's fast paths (one ``ndarray.dot`` per vector argument into work
buffers, the sum row as the finiteness check, constant matrices built once): the same
answers as the plain formulas, every bad-input error as before, no result aliasing a buffer."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pinocchio as pin
import pytest
from conftest import pinned_velocity, python_paths, random_state

import pinospine as ps
from pinospine.models import with_torque_mapping

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _plain(m, q, qd):
    """The answers of the API methods written out with the plain formulas (Pinocchio + P)."""
    P, Pinv = m.cmap.P, m.cmap.P_inv
    md, dd = m.pin_model, m.pin_model.createData()
    qp, vp = P @ q, P @ qd
    M = pin.crba(md, dd, qp)
    M = np.triu(M) + np.triu(M, 1).T
    pin.forwardKinematics(md, dd, qp)
    feet = {f: pin.updateFramePlacement(md, dd, m.foot_frame[f]).translation[[0, 2]].copy() for f in ps.FEET}
    return {"mass_matrix": P.T @ M @ P,
            "flight_acceleration": Pinv @ pin.aba(md, dd, qp, vp, np.zeros(m.n)),
            "com": pin.centerOfMass(md, dd, qp)[[0, 2]].copy(),
            "kinetic_energy": pin.computeKineticEnergy(md, dd, qp, vp),
            "feet": feet}


@pytest.mark.parametrize("mapping", ["physical", "dissertation"])
def test_fast_paths_agree_with_the_plain_formulas(model, mapping):
    m = with_torque_mapping(model, mapping)
    rng = np.random.default_rng(11)
    for _ in range(10):
        q, qd = random_state(m, rng, spread=1.0)
        ref = _plain(m, q, qd)
        np.testing.assert_allclose(m.mass_matrix(q), ref["mass_matrix"], rtol=0, atol=1e-13)
        np.testing.assert_allclose(m.flight_acceleration(q, qd), ref["flight_acceleration"], rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(m.com(q), ref["com"], rtol=0, atol=1e-15)
        assert m.kinetic_energy(q, qd) == pytest.approx(ref["kinetic_energy"], rel=1e-14)
        for f, p in m.feet(q).items():
            np.testing.assert_allclose(p, ref["feet"][f], rtol=0, atol=1e-15)
        # lists, tuples and integer arrays take the full check and give the same values (to
        # rounding: with the compiled calls a list takes the Python path, an array the C++ one)
        np.testing.assert_allclose(m.mass_matrix(list(q)), m.mass_matrix(q), rtol=0, atol=1e-13)
        np.testing.assert_allclose(m.flight_acceleration(tuple(q), list(qd)), m.flight_acceleration(q, qd),
                                   rtol=1e-13, atol=1e-12)
        qi = np.arange(m.n)
        np.testing.assert_allclose(m.com(qi), m.com(qi.astype(float)), rtol=0, atol=1e-15)


def test_mass_matrix_symmetric_without_symmetrising(model):
    assert model._crba_full  # pin's binding returns the full matrix: nothing to symmetrise
    q, _ = random_state(model, np.random.default_rng(3), spread=1.3)
    M = model.mass_matrix(q)
    np.testing.assert_array_equal(M, M.T)


@pytest.mark.parametrize("mapping", ["physical", "dissertation"])
def test_transition_impulses_match_the_jump_reference(model, mapping):
    """The public method's lean path against :meth:`QuadrupedModel._jump` (the reference the
    kernels are tested against): bit-identical at a stance transition, least squares through
    the precomputed left inverse of the joint columns within 1e-14 of ``lstsq`` at mid-flight.
    (The Python path's; the compiled calls agree with it to rounding: test_model_calls.py.)"""
    m = python_paths(with_torque_mapping(model, mapping))
    rng = np.random.default_rng(5)
    for _ in range(8):
        q, qd_b = random_state(m, rng, spread=1.0)
        qd_a = qd_b + rng.normal(0.0, 0.5, m.n)
        for foot in ps.FEET:
            a = m.transition_impulses(q, qd_b, qd_a, foot)
            b = m._jump(q, qd_b, qd_a, foot).impulses
            assert a.joints == b.joints and a.ankle == b.ankle
            np.testing.assert_array_equal(a.force, b.force)
            np.testing.assert_array_equal(a.momentum_residual, np.zeros(3))
        a = m.transition_impulses(q, qd_b, qd_a, None, tolerance=math.inf)
        b = m._jump(q, qd_b, qd_a, None).impulses
        scale = max(1.0, max(abs(v) for v in b.joints.values()))
        for j in m.joints:
            assert abs(a.joints[j] - b.joints[j]) <= 1e-14 * scale, j
        np.testing.assert_array_equal(a.momentum_residual, b.momentum_residual)
        assert a.force is None and a.ankle is None


def test_results_never_alias_a_work_buffer(model):
    """Each result is its own array: a later call (other inputs) leaves it as it was."""
    rng = np.random.default_rng(8)
    (q1, qd1), (q2, qd2) = random_state(model, rng), random_state(model, rng)
    s1, s2 = pinned_velocity(model, q1, qd1, "rear"), pinned_velocity(model, q2, qd2, "rear")
    calls = [lambda q, qd, s: model.mass_matrix(q), lambda q, qd, s: model.flight_acceleration(q, qd),
             lambda q, qd, s: model.stance_acceleration(q, s, "rear"), lambda q, qd, s: model.feet(q),
             lambda q, qd, s: model.com(q), lambda q, qd, s: model.touchdown(q, qd, "front"),
             lambda q, qd, s: model.touchdown_with_impulse(q, qd, "front"),
             lambda q, qd, s: model.transition_impulses(q, qd, s, "rear").force,
             lambda q, qd, s: model.transition_impulses(q, qd, qd, None).momentum_residual]

    def arrays(r):
        if isinstance(r, dict):
            return [a for v in r.values() for a in arrays(v)]
        if isinstance(r, tuple):
            return [a for v in r for a in arrays(v)]
        return [r]

    for call in calls:
        first = call(q1, qd1, s1)
        kept = [a.copy() for a in arrays(first)]
        call(q2, qd2, s2)
        for a, k in zip(arrays(first), kept, strict=True):
            np.testing.assert_array_equal(a, k)


def test_a_variant_has_its_own_buffers(model):
    """The dissertation-mapping variant (a shallow copy) and its base interleaved give what each gives alone."""
    dis = with_torque_mapping(model, "dissertation")
    assert dis._buf is not model._buf and dis._columns_t is not model._columns_t
    rng = np.random.default_rng(9)
    q, qd_b = random_state(model, rng)
    qd_a = qd_b + 0.3
    alone = (model.transition_impulses(q, qd_b, qd_a, "front"), dis.transition_impulses(q, qd_b, qd_a, "front"))
    for _ in range(2):
        a, b = model.transition_impulses(q, qd_b, qd_a, "front"), dis.transition_impulses(q, qd_b, qd_a, "front")
        assert a.joints == alone[0].joints and b.joints == alone[1].joints
    assert a.joints != b.joints  # the two mappings do differ at a stance transition


def _bad_vectors(n):
    return [(np.zeros(n - 1), rf"must have shape \({n},\)"), (list(range(n + 1)), rf"must have shape \({n},\)"),
            (np.zeros((n, 1)), rf"must have shape \({n},\)"), (np.r_[np.nan, np.zeros(n - 1)], "must be finite"),
            ([0.0] * (n - 1) + [-math.inf], "must be finite"), (np.full(n, np.inf), "must be finite"),
            ("abc", "must be a sequence"), (["a"] * n, "must be a sequence"), (None, r"must have shape"),
            (1.0, "must have shape"), (np.array([object()] * n), "must be a sequence")]


@pytest.mark.parametrize("warning_filter", ["ignore", "error"])
@pytest.mark.parametrize("which", range(11))
def test_every_vector_argument_keeps_its_errors(model, which, warning_filter):
    """The same error for every bad vector, also with warnings as errors (an infinite entry
    meets the zeros of P in the map: numpy's "invalid value" warning is caught, the error follows)."""
    n = model.n
    q = np.linspace(0.1, 0.7, n)
    q[1] = 1.0
    qd = np.zeros(n)
    bad, message = _bad_vectors(n)[which]
    calls = {"q": [lambda v: model.mass_matrix(v), lambda v: model.com(v), lambda v: model.feet(v),
                   lambda v: model.flight_acceleration(v, qd), lambda v: model.kinetic_energy(v, qd),
                   lambda v: model.stance_acceleration(v, qd, "rear"), lambda v: model.touchdown(v, qd, "front"),
                   lambda v: model.transition_impulses(v, qd, qd, "rear"),
                   lambda v: model.transition_impulses(v, qd, qd)],
             "qd": [lambda v: model.flight_acceleration(q, v), lambda v: model.kinetic_energy(q, v),
                    lambda v: model.stance_acceleration(q, v, "rear"), lambda v: model.touchdown(q, v, "front")],
             "qd_before": [lambda v: model.transition_impulses(q, v, qd, "rear"),
                           lambda v: model.transition_impulses(q, v, qd)],
             "qd_after": [lambda v: model.transition_impulses(q, qd, v, "front"),
                          lambda v: model.transition_impulses(q, qd, v)]}
    for name, fns in calls.items():
        for fn in fns:
            with warnings.catch_warnings():
                warnings.simplefilter(warning_filter)
                with pytest.raises(ps.PinospineError, match=f"^{name} {message}") as info:
                    fn(bad)
            assert info.value.__context__ is info.value.__cause__  # as before: not chained to the fast path


def test_foot_torque_and_order_errors(model):
    n = model.n
    q, qd = np.linspace(0.1, 0.7, n), np.zeros(n)
    for foot in (None, "middle", 0, ["rear"], "Rear"):
        for fn in (lambda f: model.stance_acceleration(q, qd, f), lambda f: model.touchdown(q, qd, f),
                   lambda f: model.touchdown_with_impulse(q, qd, f)):
            with pytest.raises(ps.PinospineError, match="foot must be one of 'rear', 'front'"):
                fn(foot)
        if foot is not None:
            with pytest.raises(ps.PinospineError, match="foot must be one of"):
                model.transition_impulses(q, qd, qd, foot)
    # the foot is checked before the vectors in stance_acceleration and touchdown, after them in transition_impulses
    with pytest.raises(ps.PinospineError, match="foot"):
        model.stance_acceleration(np.zeros(2), qd, "x")
    with pytest.raises(ps.PinospineError, match="foot"):
        model.touchdown(np.zeros(2), qd, "x")
    with pytest.raises(ps.PinospineError, match="^q must have shape"):
        model.transition_impulses(np.zeros(2), qd, qd, "x")
    bad_torques = [({"elbow": 1.0}, "unknown joint 'elbow'"),
                   ({"hip_rear": float("nan")}, r"torques\['hip_rear'\] must be finite"),
                   ({"hip_rear": "a"}, "must be a number"), ({"hip_rear": 1.0, "knee_front": math.inf}, "knee_front"),
                   ([1.0], "must be a mapping"), (3.0, "must be a mapping")]
    for torques, message in bad_torques:
        for fn in (lambda t: model.flight_acceleration(q, qd, t), lambda t: model.stance_acceleration(q, qd, "rear", t),
                   lambda t: model.torque_vector(t)):
            with pytest.raises(ps.PinospineError, match=message):
                fn(torques)
    with pytest.raises(OverflowError):
        model.flight_acceleration(q, qd, {"hip_rear": 10 ** 400})
    torques = {"knee_rear": 1.0, "hip_rear": -2.0, "hip_front": 3.0, "knee_front": 0.5}
    np.testing.assert_array_equal(model._tau(torques), model.cmap.pin_torque(torques))
    with pytest.raises(ps.PinospineError, match="moves the pinned rear foot"):
        model.stance_acceleration(q, np.ones(n), "rear")
    with pytest.raises(ps.ImpulseError, match="momenta"):
        model.transition_impulses(q, qd, np.ones(n))
