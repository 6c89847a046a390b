"""Compare pinospine against an independent symbolic Lagrangian derivation.

The reference (``tests/reference/lagrange.py``) is derived with sympy from the
formulas of ``docs/conventions.md`` alone. The tests come in two groups:

* ``test_reference_*``: self-checks of the reference that need no package
  (equations of motion, energy and momentum balances, contact constraints).
* ``test_package_*``: the package's public API against the reference at
  seeded random states; they skip while ``pinospine`` is not importable.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

try:
    from tests.reference import lagrange as ref
except ImportError:  # tests/ is not a package: import the reference by path
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from reference import lagrange as ref

MODELS = ref.MODEL_NAMES
FEET = ref.FEET
N_STATES = 4
RTOL = 1e-9
ATOL = 1e-9

EXPECTED_COORDINATES = {
    "rigid": ("x", "z", "theta", "alpha1", "alpha2", "alpha3", "alpha4"),
    "articulated": ("x", "z", "theta1", "theta2", "alpha1", "alpha2", "alpha3", "alpha4"),
}


# ---------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def reference():
    """Both reference models, built once per module (symbolic build ~3 s).

    The articulated torso halves use Appendix B's Il3/8 = 0.0578125 kg*m^2 (Table 3.3 prints it
    rounded to 0.0578); docs/models.md records the choice.
    """
    return {"rigid": ref.get_model("rigid"), "articulated": ref.get_model("articulated", 0.4625 / 8)}


@pytest.fixture(scope="module")
def package():
    """Both pinospine models, loaded once; skips while the package is missing."""
    ps = pytest.importorskip("pinospine")
    return {name: ps.load_model(name) for name in MODELS}


def _state(model, k):
    """Seeded random state ``(q, qd, torques, rng)`` number ``k`` of ``model``.

    Angles are uniform in [-0.8, 0.8] rad, (x, z) in [-1, 1] x [0.4, 1.0] m,
    velocities ~ N(0, 2), joint torques ~ N(0, 20) N m on every joint.
    """
    n = model.n
    rng = np.random.default_rng(1000 * MODELS.index(model.name) + 17 * k + 3)
    q = np.empty(n)
    q[0] = rng.uniform(-1.0, 1.0)
    q[1] = rng.uniform(0.4, 1.0)
    q[2:] = rng.uniform(-0.8, 0.8, n - 2)
    qd = rng.normal(0.0, 2.0, n)
    torques = {j: float(rng.normal(0.0, 20.0)) for j in model.joints}
    return q, qd, torques, rng


def _stance_qd(model, q, qd, foot):
    """Project ``qd`` onto the null space of the foot Jacobian (foot at rest)."""
    J = model.foot_jacobian(q, foot)
    return qd - np.linalg.pinv(J) @ (J @ qd)


def _close(actual, desired, what):
    np.testing.assert_allclose(
        np.asarray(actual, dtype=float),
        np.asarray(desired, dtype=float),
        rtol=RTOL,
        atol=ATOL,
        err_msg=what,
    )


def _along(model, q, qd, qdd, h):
    """Point ``h`` seconds along the second-order Taylor trajectory."""
    return q + h * qd + 0.5 * h * h * qdd, qd + h * qdd


states = pytest.mark.parametrize("k", range(N_STATES))
models = pytest.mark.parametrize("name", MODELS)
feet = pytest.mark.parametrize("foot", FEET)
with_torques = pytest.mark.parametrize("torqued", [False, True], ids=["passive", "torques"])


# ---------------------------------------------------------------- self-checks
@models
def test_reference_parameters(reference, name):
    """Total mass 24 kg, symmetric positive-definite M, PE = m g z_com."""
    m = reference[name]
    assert m.total_mass == pytest.approx(24.0, abs=1e-12)
    for k in range(N_STATES):
        q, qd, _, _ = _state(m, k)
        M = m.mass_matrix(q)
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-14)
        assert np.all(np.linalg.eigvalsh(M) > 0)
        assert m.potential_energy(q) == pytest.approx(m.total_mass * ref.GRAVITY * m.com(q)[1], rel=1e-13)
        assert m.kinetic_energy(q, qd) == pytest.approx(0.5 * qd @ M @ qd, rel=1e-12)


@models
@states
def test_reference_joint_torque_columns(reference, name, k):
    """Joint torque columns follow docs/conventions.md section 2."""
    m = reference[name]
    idx = {c: i for i, c in enumerate(EXPECTED_COORDINATES[name])}
    expected = {
        "knee_rear": {"alpha1": 1.0, "alpha2": -1.0},
        "hip_rear": {"alpha2": 1.0},
        "hip_front": {"alpha3": 1.0},
        "knee_front": {"alpha4": 1.0, "alpha3": -1.0},
        "spine": {"theta2": 1.0, "theta1": -1.0},
    }
    _, _, torques, _ = _state(m, k)
    Q = np.zeros(m.n)
    for joint, value in torques.items():
        for coord, coeff in expected[joint].items():
            Q[idx[coord]] += coeff * value
    _close(m.generalized_torques(torques), Q, "generalized torques")


@models
@states
@feet
def test_reference_kinematic_derivatives(reference, name, k, foot):
    """Foot Jacobian and Jdot qd agree with central finite differences."""
    m = reference[name]
    q, qd, _, _ = _state(m, k)
    h = 1e-6
    J_fd = np.column_stack(
        [(m.foot_position(q + h * e, foot) - m.foot_position(q - h * e, foot)) / (2 * h) for e in np.eye(m.n)]
    )
    np.testing.assert_allclose(m.foot_jacobian(q, foot), J_fd, rtol=1e-7, atol=1e-8)
    # Jdot qd = d/dt (J(q(t)) qd) at fixed qd along q(t) = q + t qd.
    Jdqd_fd = (m.foot_jacobian(q + h * qd, foot) - m.foot_jacobian(q - h * qd, foot)) @ qd / (2 * h)
    np.testing.assert_allclose(m.foot_jacobian_dot_times_qd(q, qd, foot), Jdqd_fd, rtol=1e-6, atol=1e-6)
    vc_fd = (m.com(q + h * qd) - m.com(q - h * qd)) / (2 * h)
    np.testing.assert_allclose(m.com_velocity(q, qd), vc_fd, rtol=1e-7, atol=1e-8)


@models
@states
@with_torques
def test_reference_flight_balances(reference, name, k, torqued):
    """Flight: M qdd + bias = Q, power balance, ballistic COM, conserved H_com."""
    m = reference[name]
    q, qd, torques, _ = _state(m, k)
    torques = torques if torqued else None
    Q = m.generalized_torques(torques)
    qdd = m.flight_acceleration(q, qd, torques)
    _close(m.mass_matrix(q) @ qdd + m.bias(q, qd), Q, "M qdd + bias = Q")

    # Central differences along the Taylor trajectory: O(h^2) truncation
    # (qdd reaches ~500 rad/s^2 under the random torques), O(eps/h) round-off.
    h = 1e-6

    def energy(s):
        return m.kinetic_energy(*s) + m.potential_energy(s[0])

    plus, minus = _along(m, q, qd, qdd, h), _along(m, q, qd, qdd, -h)
    dE = (energy(plus) - energy(minus)) / (2 * h)
    assert dE == pytest.approx(Q @ qd, rel=1e-6, abs=1e-5)
    # Joint torques are internal: the COM falls freely and H_com is constant.
    dvc = (m.com_velocity(*plus) - m.com_velocity(*minus)) / (2 * h)
    np.testing.assert_allclose(dvc, [0.0, -ref.GRAVITY], rtol=0, atol=1e-5)
    dH = (m.angular_momentum(*plus) - m.angular_momentum(*minus)) / (2 * h)
    assert dH == pytest.approx(0.0, abs=1e-5)


@models
@with_torques
def test_reference_flight_rk4_energy(reference, name, torqued):
    """RK4 flight with constant joint torques: E(T) - E(0) = Q . (q(T) - q(0))."""
    m = reference[name]
    q0, qd0, torques, _ = _state(m, 0)
    torques = torques if torqued else None
    Q = m.generalized_torques(torques)

    def f(s):
        return np.concatenate([s[m.n :], m.flight_acceleration(s[: m.n], s[m.n :], torques)])

    def energy(s):
        return m.kinetic_energy(s[: m.n], s[m.n :]) + m.potential_energy(s[: m.n])

    s = np.concatenate([q0, qd0])
    dt, steps = 1e-4, 1000
    for _ in range(steps):
        k1 = f(s)
        k2 = f(s + 0.5 * dt * k1)
        k3 = f(s + 0.5 * dt * k2)
        k4 = f(s + dt * k3)
        s = s + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    work = Q @ (s[: m.n] - q0)
    assert energy(s) - energy(np.concatenate([q0, qd0])) == pytest.approx(work, abs=1e-6)


@models
@states
@feet
@with_torques
def test_reference_stance_kkt(reference, name, k, foot, torqued):
    """Stance: foot acceleration zero, M qdd + bias = Q + J^T F, Newton on the COM."""
    m = reference[name]
    q, qd, torques, _ = _state(m, k)
    torques = torques if torqued else None
    qd = _stance_qd(m, q, qd, foot)
    J = m.foot_jacobian(q, foot)
    _close(J @ qd, np.zeros(2), "foot at rest")
    qdd, F = m.stance_acceleration(q, qd, foot, torques)
    _close(J @ qdd + m.foot_jacobian_dot_times_qd(q, qd, foot), np.zeros(2), "J qdd + Jd qd")
    _close(
        m.mass_matrix(q) @ qdd + m.bias(q, qd),
        m.generalized_torques(torques) + J.T @ F,
        "M qdd + bias = Q + J^T F",
    )
    h = 1e-6
    plus, minus = _along(m, q, qd, qdd, h), _along(m, q, qd, qdd, -h)
    dvc = (m.com_velocity(*plus) - m.com_velocity(*minus)) / (2 * h)
    np.testing.assert_allclose(m.total_mass * dvc, F + [0.0, -m.total_mass * ref.GRAVITY], rtol=0, atol=1e-3)


@models
@states
@feet
def test_reference_transition_impulses(reference, name, k, foot):
    """Stance impulses reproduce M dqd; the ankle impulse acts on the lower leg."""
    m = reference[name]
    q, _, _, rng = _state(m, k)
    dqd = rng.normal(0.0, 2.0, m.n)
    joints, force, ankle = m.transition_impulses(q, dqd, foot)
    rebuilt = (
        m.generalized_torques(joints) + m.foot_jacobian(q, foot).T @ force + m.ankle_columns[foot] * ankle
    )
    _close(rebuilt, m.mass_matrix(q) @ dqd, "impulse reconstruction")
    coords = EXPECTED_COORDINATES[name]
    torso = "theta" if name == "rigid" else ("theta1" if foot == "rear" else "theta2")
    leg = "alpha1" if foot == "rear" else "alpha4"
    expected = np.zeros(m.n)
    expected[coords.index(torso)] = expected[coords.index(leg)] = 1.0
    _close(m.ankle_columns[foot], expected, "ankle column")


@models
@states
def test_reference_flight_impulses(reference, name, k):
    """Joint impulses alone preserve linear and COM angular momentum."""
    m = reference[name]
    q, qd, _, rng = _state(m, k)
    impulses = {j: float(rng.normal(0.0, 2.0)) for j in m.joints}
    dqd = np.linalg.solve(m.mass_matrix(q), m.generalized_torques(impulses))
    _close(m.com_velocity(q, qd + dqd), m.com_velocity(q, qd), "COM velocity")
    assert m.angular_momentum(q, qd + dqd) == pytest.approx(m.angular_momentum(q, qd), rel=1e-11, abs=1e-11)
    joints, force, ankle = m.transition_impulses(q, dqd, None)
    assert force is None and ankle is None
    _close([joints[j] for j in m.joints], [impulses[j] for j in m.joints], "joint impulses")


@models
@states
@feet
def test_reference_touchdown(reference, name, k, foot):
    """Plastic touchdown stops the foot, loses energy and needs only a foot force."""
    m = reference[name]
    q, qd, _, _ = _state(m, k)
    qd_plus = m.touchdown(q, qd, foot)
    _close(m.foot_jacobian(q, foot) @ qd_plus, np.zeros(2), "foot velocity after impact")
    assert m.kinetic_energy(q, qd_plus) <= m.kinetic_energy(q, qd) + 1e-12
    joints, force, ankle = m.transition_impulses(q, qd_plus - qd, foot)
    _close([joints[j] for j in m.joints] + [ankle], np.zeros(len(m.joints) + 1), "no torque")


# ---------------------------------------------------------------- package vs reference
@models
def test_package_metadata(reference, package, name):
    """Coordinates, joints and total mass match docs/conventions.md."""
    pkg, m = package[name], reference[name]
    assert tuple(pkg.coordinates) == EXPECTED_COORDINATES[name]
    assert set(pkg.joints) == set(m.joints)
    assert float(pkg.total_mass) == pytest.approx(m.total_mass, rel=1e-12)


@models
@states
def test_package_mass_matrix(reference, package, name, k):
    """Joint-space mass matrix."""
    pkg, m = package[name], reference[name]
    q, _, _, _ = _state(m, k)
    _close(pkg.mass_matrix(q), m.mass_matrix(q), f"{name} mass matrix, state {k}")


@models
@states
@with_torques
def test_package_flight_acceleration(reference, package, name, k, torqued):
    """Flight accelerations, passive and with a random torque on every joint."""
    pkg, m = package[name], reference[name]
    q, qd, torques, _ = _state(m, k)
    torques = torques if torqued else None
    _close(
        pkg.flight_acceleration(q, qd, torques=torques),
        m.flight_acceleration(q, qd, torques),
        f"{name} flight qdd, state {k}, torques={torques}",
    )


@models
@states
@feet
@with_torques
def test_package_stance_acceleration(reference, package, name, k, foot, torqued):
    """Stance accelerations and ground force with either foot pinned."""
    pkg, m = package[name], reference[name]
    q, qd, torques, _ = _state(m, k)
    torques = torques if torqued else None
    qd = _stance_qd(m, q, qd, foot)
    qdd, F = pkg.stance_acceleration(q, qd, foot, torques=torques)
    qdd_ref, F_ref = m.stance_acceleration(q, qd, foot, torques)
    _close(qdd, qdd_ref, f"{name} {foot} stance qdd, state {k}")
    _close(F, F_ref, f"{name} {foot} stance ground force, state {k}")


@models
@states
def test_package_energies(reference, package, name, k):
    """Kinetic energy and PE = m_total g z_com."""
    pkg, m = package[name], reference[name]
    q, qd, _, _ = _state(m, k)
    _close(pkg.kinetic_energy(q, qd), m.kinetic_energy(q, qd), f"{name} KE, state {k}")
    _close(pkg.potential_energy(q), m.potential_energy(q), f"{name} PE, state {k}")


@models
@states
def test_package_com_and_feet(reference, package, name, k):
    """Centre of mass and foot positions."""
    pkg, m = package[name], reference[name]
    q, _, _, _ = _state(m, k)
    _close(pkg.com(q), m.com(q), f"{name} COM, state {k}")
    feet_pkg = pkg.feet(q)
    for foot in FEET:
        _close(feet_pkg[foot], m.foot_position(q, foot), f"{name} {foot} foot, state {k}")


@models
@states
@feet
def test_package_transition_impulses_stance(reference, package, name, k, foot):
    """Joint, foot-force and ankle impulses of a random velocity jump."""
    pkg, m = package[name], reference[name]
    q, qd, _, rng = _state(m, k)
    dqd = rng.normal(0.0, 2.0, m.n)
    res = pkg.transition_impulses(q, qd, qd + dqd, foot=foot)
    joints, force, ankle = m.transition_impulses(q, dqd, foot)
    _close(
        [res.joints[j] for j in m.joints],
        [joints[j] for j in m.joints],
        f"{name} {foot} joint impulses, state {k}",
    )
    assert res.force is not None and res.ankle is not None
    _close(res.force, force, f"{name} {foot} force impulse, state {k}")
    _close(res.ankle, ankle, f"{name} {foot} ankle impulse, state {k}")


@models
@states
def test_package_transition_impulses_flight(reference, package, name, k):
    """Joint impulses of a momentum-preserving jump (dqd = M^-1 D_G I)."""
    pkg, m = package[name], reference[name]
    q, qd, _, rng = _state(m, k)
    impulses = {j: float(rng.normal(0.0, 2.0)) for j in m.joints}
    dqd = np.linalg.solve(m.mass_matrix(q), m.generalized_torques(impulses))
    res = pkg.transition_impulses(q, qd, qd + dqd, foot=None)
    _close(
        [res.joints[j] for j in m.joints],
        [impulses[j] for j in m.joints],
        f"{name} flight joint impulses, state {k}",
    )
    assert res.force is None and res.ankle is None


@models
@states
@feet
def test_package_touchdown(reference, package, name, k, foot):
    """Velocities after a plastic touchdown."""
    pkg, m = package[name], reference[name]
    q, qd, _, _ = _state(m, k)
    _close(pkg.touchdown(q, qd, foot), m.touchdown(q, qd, foot), f"{name} {foot} touchdown")
