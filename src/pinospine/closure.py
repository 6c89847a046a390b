"""The mid-flight closure (docs/formulation.md, "Closure", step 8): the whole-body pitch at the
apex and its exact derivatives.

At 1a1b only joint impulses act, so the angular momentum about the centre of mass must agree
on both sides; it is fixed separately by the two extended flights' fixed points. The whole-body
pitch at the apex is solved so that it does (:class:`pinospine.stride.StrideProblem`); this
module holds the pitch itself, its generator and the tangents that make the Newton iteration
on it exact (a flight is invariant under a whole-body pitch about its centre of mass).
"""

from __future__ import annotations

import numpy as np

from .fixed_points import FixedPoint
from .models import QuadrupedModel


def rotate_apex(model: QuadrupedModel, angles_1b: np.ndarray, delta: float) -> np.ndarray:
    """Apex angles with the whole body pitched by ``delta`` (torso angles; legs are relative)."""
    a = angles_1b.copy()
    a[: 1 if model.kind == "rigid" else 2] += delta
    return a


_ROTATION = np.array([[0.0, -1.0], [1.0, 0.0]])  # d/d(eps) of a counter-clockwise rotation by eps of (x, z)


def rotation_generator(model: QuadrupedModel, q: np.ndarray) -> np.ndarray:
    """``d/d eps`` of configuration ``q`` pitched as a whole by ``eps`` about its centre of mass
    (thesis coordinates: the base point turns about the centre of mass, the torso angles grow
    by eps, the relative leg angles stay)."""
    r = np.zeros(model.n)
    r[:2] = _ROTATION @ (q[:2] - model._com_and_feet(q)[0])
    r[2: 3 if model.kind == "rigid" else 4] = 1.0
    return r


def rotation_velocity(model: QuadrupedModel, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """``d/d eps`` of velocity ``qd`` carried along by that pitch (the base velocity relative to
    the centre of mass's turns with the body)."""
    w = np.zeros(model.n)
    w[:2] = _ROTATION @ (qd[:2] - model._momentum(q, qd)[:2] / model.total_mass)
    return w


def closure_tangents(model: QuadrupedModel, q_apex: np.ndarray, q_touchdown: np.ndarray, q_liftoff: np.ndarray,
                      f1b: FixedPoint, f1a: FixedPoint):
    """Derivatives with respect to the apex pitch delta of the mid-flight closure and of the two
    extended flights' fixed points: ``(dDL/d delta, dqd0_1b/d delta, dqd0_1a/d delta)``, or None
    without both Jacobians.

    1a ends at the pitched apex: ``J1a dqd0_1a = rho(q_apex)`` (rho: the pitch generator). 1b
    starts there. A flight has no external torque about its centre of mass and no internal
    force that depends on orientation, so pitching a solution as a whole gives a solution; with
    ``Phi`` the flight map this reads ``Phi_q rho(q0) + J w = rho(q1)`` (w: how the pitch carries
    the velocity), whence ``dqd0_1b = w - J1b^-1 rho(q_touchdown)``. The angular momentum about
    the centre of mass is invariant under the same pitch, so
    ``dL_1b = -A J1b^-1 rho(q_touchdown)`` and ``dL_1a = A J1a^-1 rho(q_apex)``, with ``A x`` the
    angular momentum of velocity ``x`` (linear in it). Checked against finite differences of
    re-solved flights in tests/test_closure.py.
    """
    if f1b.jacobian is None or f1a.jacobian is None:
        return None
    try:
        a = np.linalg.solve(f1b.jacobian, rotation_generator(model, q_touchdown))
        b = np.linalg.solve(f1a.jacobian, rotation_generator(model, q_apex))
    except np.linalg.LinAlgError:
        return None
    slope = -float(model._momentum(q_apex, a)[2]) - float(model._momentum(q_liftoff, b)[2])
    return slope, rotation_velocity(model, q_apex, f1b.qd0) - a, b


def closure_features(model: QuadrupedModel, x: np.ndarray, speed: float, sf: float, torques: dict,
                     timing: tuple[float, float, float] | None = None) -> np.ndarray:
    """What the solved apex pitch depends on: the decision without its whole-body apex pitch
    (the articulated model keeps the apex spine angle), the speed, SF and the torques, and with
    free timing its timing values (durations x 10, speed x 0.1: comparable to angles in rad)."""
    k = model.n - 2
    apex = x[1:k] if model.kind == "rigid" else np.concatenate([[x[1] - x[0]], x[2:k]])
    f = np.concatenate([apex, x[k: 5 * k + 1], [speed, sf, 1e-3 * torques["hip_rear"],
                                                1e-3 * torques["hip_front"]]])
    if timing is not None:
        f = np.concatenate([f, [10.0 * timing[0], 10.0 * timing[1], 0.1 * timing[2]]])
    return f



__all__ = ["closure_features", "closure_tangents", "rotate_apex", "rotation_generator", "rotation_velocity"]
