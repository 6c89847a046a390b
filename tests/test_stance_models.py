"""Stance trees re-rooted at the foot agree with the flight model's KKT contact dynamics."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import pinned_velocity, random_state

import pinospine as ps
from pinospine.stance_models import build_stance_model


@pytest.mark.parametrize("foot", ps.FEET)
def test_tree_matches_contact_dynamics(model, foot):
    st = build_stance_model(model, foot)
    assert st.model.nv == model.n - 2
    np.testing.assert_allclose(st.S_inv @ st.S, np.eye(model.n - 2), atol=1e-15)
    rng = np.random.default_rng(31)
    for _ in range(5):
        q, qd = random_state(model, rng)
        qd = pinned_velocity(model, q, qd, foot)
        torques = {j: rng.normal(0, 20) for j in model.joints}
        qdd, force = model.stance_acceleration(q, qd, foot, torques)
        qt, vt = st.to_tree(q, qd)
        q2, qd2 = st.to_thesis(qt, vt, model.feet(q)[foot])
        np.testing.assert_allclose(q2, q, atol=1e-14)
        np.testing.assert_allclose(qd2, qd, atol=1e-13)
        a = pin.aba(st.model, st.data, qt, vt, st.torque(model.torque_vector(torques)))
        np.testing.assert_allclose(st.S_inv @ a, qdd[2:], atol=1e-10)
        np.testing.assert_allclose(st.ground_force(qt, vt, a), force, atol=1e-10)
        # the tree's mass matrix is the flight mass matrix restricted to the pinned motions
        J = model.foot_jacobian(q, foot)
        null = np.linalg.svd(J)[2][2:].T  # basis of velocities that keep the foot at rest
        Mt = pin.crba(st.model, st.data, qt)
        Mt = np.triu(Mt) + np.triu(Mt, 1).T
        E = np.vstack([-np.linalg.solve(J[:, :2], J[:, 2:]), np.eye(model.n - 2)]) @ st.S_inv
        np.testing.assert_allclose(Mt, E.T @ model.mass_matrix(q) @ E, atol=1e-12)
        assert null.shape[1] == model.n - 2
