"""Symbolic Lagrangian reference for the planar quadruped models.

Everything here is derived from the formulas of ``docs/conventions.md`` and the
parameters of Tables 3.1 / 3.3 / B.1 / B.2 of the dissertation, independently
of pinospine's implementation (nothing from the package is imported or read).

Conventions (docs/conventions.md sections 1 and 2)
--------------------------------------------------
* x forward, z up, gravity ``G = 9.81`` m/s^2 along -z, all angles CCW positive.
* Leg segment direction at absolute angle ``phi``: ``d(phi) = (sin phi, -cos phi)``.
* Rigid model, ``q = (x, z, theta, alpha1, alpha2, alpha3, alpha4)``, (x, z) the
  torso centre; hips at ``(x, z) -/+ a (cos theta, sin theta)``.
* Articulated model, ``q = (x, z, theta1, theta2, alpha1, ..., alpha4)``, (x, z)
  the spine joint; torso-half centres of mass at ``(x, z) -/+ (a/2) u(theta_i)``,
  hips at ``(x, z) -/+ a u(theta_i)``.
* Upper legs hang along ``d(theta + alpha2)`` (rear) and ``d(theta + alpha3)``
  (front), lower legs along ``d(theta + alpha1)`` (rear) and
  ``d(theta + alpha4)`` (front), with the rear/front torso angle in the
  articulated model.
* Joint torques: ``knee_rear`` +G on alpha1, -G on alpha2; ``hip_rear`` +G on
  alpha2; ``hip_front`` +G on alpha3; ``knee_front`` +G on alpha4, -G on alpha3;
  ``spine`` +G on theta2, -G on theta1.
* A ground force ``F = (Fx, Fz)`` on a foot enters as ``J_foot^T F``; an ankle
  torque (CCW positive on the stance lower leg) enters as the gradient of that
  lower leg's absolute angle.

The equations of motion are ``M(q) qdd + bias(q, qd) = Q`` with
``L = T - V``, ``M = d^2 T / d qd^2`` and
``bias = d/dt(dT/dqd)|_{qdd=0} - dT/dq + dV/dq``.

The symbolic build happens once per model (``get_model`` is cached) and all
numeric functions are ``sympy.lambdify``-ed with numpy and common
sub-expression elimination.
"""

from __future__ import annotations

import functools

import numpy as np
import sympy as sp

__all__ = ["FEET", "GRAVITY", "MODEL_NAMES", "ReferenceModel", "get_model"]

#: Gravitational acceleration (m/s^2), acting along -z.
GRAVITY = 9.81

#: Half torso length (rigid) / torso-half length (articulated), m.
A = 0.3
#: Lower and upper leg lengths, m.
L1 = 0.3
L2 = 0.3
#: Distance from a leg segment's proximal joint to its centre of mass, m.
S1 = 0.15
S2 = 0.15
#: Leg segment masses (kg) and inertias about their own centres (kg m^2).
M_LEG = 2.25
I_LEG = 0.0173
#: Rigid torso mass and inertia about its centre.
M_TORSO_RIGID = 15.0
I_TORSO_RIGID = 0.4625
#: Articulated torso-half mass and inertia about its own centre of mass
#: (Tables 3.3 / B.2). Note: the Appendix B Mathematica code uses Il3 / 8 with
#: the rigid torso's Il3 = 0.4625, i.e. 0.0578125, which the table rounds to
#: 0.0578; pass ``torso_half_inertia`` to build the reference with another value.
M_TORSO_HALF = 7.5
I_TORSO_HALF = 0.0578

MODEL_NAMES = ("rigid", "articulated")
FEET = ("rear", "front")

_COORDINATES = {
    "rigid": ("x", "z", "theta", "alpha1", "alpha2", "alpha3", "alpha4"),
    "articulated": ("x", "z", "theta1", "theta2", "alpha1", "alpha2", "alpha3", "alpha4"),
}

_JOINTS = {
    "rigid": ("hip_rear", "knee_rear", "hip_front", "knee_front"),
    "articulated": ("hip_rear", "knee_rear", "hip_front", "knee_front", "spine"),
}


def _u(phi):
    """Unit vector along a torso segment at angle ``phi`` (nose direction)."""
    return sp.Matrix([sp.cos(phi), sp.sin(phi)])


def _d(phi):
    """Unit vector along a leg segment at absolute angle ``phi``."""
    return sp.Matrix([sp.sin(phi), -sp.cos(phi)])


def _geometry(name, q, torso_half_inertia=I_TORSO_HALF):
    """Bodies, feet and joint/ankle generalized-force columns of a model.

    Parameters
    ----------
    name : {"rigid", "articulated"}
        Model name.
    q : list of sympy.Symbol
        Generalized coordinates in thesis order.
    torso_half_inertia : float, optional
        Inertia of each articulated torso half about its own centre of mass.

    Returns
    -------
    bodies : list of tuple
        ``(mass, inertia, com (2x1 Matrix), absolute_angle)`` for every body.
    feet : dict
        ``{"rear": (2x1 Matrix), "front": (2x1 Matrix)}`` foot points.
    lower_leg_angle : dict
        Absolute angle of the lower leg of each foot.
    joint_torque_map : dict
        ``{joint: {coordinate index: coefficient}}`` (docs/conventions.md section 2).
    """
    p = sp.Matrix([q[0], q[1]])
    if name == "rigid":
        _, _, th, a1, a2, a3, a4 = q
        th_r = th_f = th
        i_a1, i_a2, i_a3, i_a4 = 3, 4, 5, 6
        torso = [(M_TORSO_RIGID, I_TORSO_RIGID, p, th)]
        joint_map = {}
    elif name == "articulated":
        _, _, th_r, th_f, a1, a2, a3, a4 = q
        i_a1, i_a2, i_a3, i_a4 = 4, 5, 6, 7
        torso = [
            (M_TORSO_HALF, torso_half_inertia, p - (A / 2) * _u(th_r), th_r),
            (M_TORSO_HALF, torso_half_inertia, p + (A / 2) * _u(th_f), th_f),
        ]
        joint_map = {"spine": {3: 1.0, 2: -1.0}}
    else:
        raise ValueError(f"unknown model {name!r}; expected one of {MODEL_NAMES}")

    hip_r = p - A * _u(th_r)
    hip_f = p + A * _u(th_f)
    phi_ur, phi_lr = th_r + a2, th_r + a1
    phi_uf, phi_lf = th_f + a3, th_f + a4
    knee_r = hip_r + L2 * _d(phi_ur)
    knee_f = hip_f + L2 * _d(phi_uf)
    foot_r = knee_r + L1 * _d(phi_lr)
    foot_f = knee_f + L1 * _d(phi_lf)

    bodies = torso + [
        (M_LEG, I_LEG, hip_r + S2 * _d(phi_ur), phi_ur),
        (M_LEG, I_LEG, knee_r + S1 * _d(phi_lr), phi_lr),
        (M_LEG, I_LEG, hip_f + S2 * _d(phi_uf), phi_uf),
        (M_LEG, I_LEG, knee_f + S1 * _d(phi_lf), phi_lf),
    ]
    joint_map.update(
        {
            "knee_rear": {i_a1: 1.0, i_a2: -1.0},
            "hip_rear": {i_a2: 1.0},
            "hip_front": {i_a3: 1.0},
            "knee_front": {i_a4: 1.0, i_a3: -1.0},
        }
    )
    feet = {"rear": foot_r, "front": foot_f}
    lower = {"rear": phi_lr, "front": phi_lf}
    return bodies, feet, lower, joint_map


def _lambdify(args, expr):
    """Lambdify ``expr`` with numpy and common sub-expression elimination."""
    return sp.lambdify(args, expr, modules="numpy", cse=True)


class ReferenceModel:
    """Numeric reference dynamics of one model, built from a symbolic Lagrangian.

    Parameters
    ----------
    name : {"rigid", "articulated"}
        Model name.
    torso_half_inertia : float, optional
        Inertia of each articulated torso half about its own centre of mass
        (default: Table 3.3's 0.0578 kg m^2); ignored by the rigid model.

    Attributes
    ----------
    name : str
        Model name.
    coordinates : tuple of str
        Generalized coordinate names in thesis order.
    joints : tuple of str
        Actuated joint names.
    n : int
        Number of generalized coordinates.
    total_mass : float
        Sum of all body masses (24 kg for both models).
    joint_columns : numpy.ndarray
        ``(n, n_joints)`` matrix ``D_G``: column ``j`` is the generalized force
        of a unit torque on ``joints[j]``.
    ankle_columns : dict
        ``{foot: (n,) array}``, generalized force of a unit CCW ankle torque
        on that foot's lower leg.
    """

    def __init__(self, name, torso_half_inertia=I_TORSO_HALF):
        if name not in MODEL_NAMES:
            raise ValueError(f"unknown model {name!r}; expected one of {MODEL_NAMES}")
        self.name = name
        self.coordinates = _COORDINATES[name]
        self.joints = _JOINTS[name]
        n = len(self.coordinates)
        self.n = n

        q = list(sp.symbols(" ".join(f"q_{c}" for c in self.coordinates), real=True))
        qd = list(sp.symbols(" ".join(f"qd_{c}" for c in self.coordinates), real=True))
        qv, qdv = sp.Matrix(q), sp.Matrix(qd)
        bodies, feet, lower, joint_map = _geometry(name, q, torso_half_inertia)

        # Kinetic and potential energy.
        T = sp.Integer(0)
        V = sp.Integer(0)
        mass = 0.0
        mcom = sp.zeros(2, 1)
        for m_i, inertia_i, c_i, phi_i in bodies:
            v_i = c_i.jacobian(qv) * qdv
            w_i = (sp.Matrix([phi_i]).jacobian(qv) * qdv)[0]
            T += sp.Rational(1, 2) * m_i * (v_i.dot(v_i)) + sp.Rational(1, 2) * inertia_i * w_i**2
            V += m_i * GRAVITY * c_i[1]
            mass += m_i
            mcom += m_i * c_i
        self.total_mass = float(mass)
        com = mcom / mass
        com_vel = com.jacobian(qv) * qdv
        # Angular momentum about the whole-body centre of mass (scalar, CCW).
        H = sp.Integer(0)
        for m_i, inertia_i, c_i, phi_i in bodies:
            v_i = c_i.jacobian(qv) * qdv
            w_i = (sp.Matrix([phi_i]).jacobian(qv) * qdv)[0]
            r_i = c_i - com
            H += m_i * (r_i[0] * v_i[1] - r_i[1] * v_i[0]) + inertia_i * w_i

        # Lagrange's equations: M qdd + bias = Q.
        dT_dqd = sp.Matrix([T.diff(v) for v in qd])
        M = dT_dqd.jacobian(qdv)
        bias = (
            dT_dqd.jacobian(qv) * qdv - sp.Matrix([T.diff(v) for v in q]) + sp.Matrix([V.diff(v) for v in q])
        )

        self._M = _lambdify([q], M)
        self._bias = _lambdify([q, qd], bias)
        self._T = _lambdify([q, qd], T)
        self._V = _lambdify([q], V)
        self._com = _lambdify([q], com)
        self._com_vel = _lambdify([q, qd], com_vel)
        self._H = _lambdify([q, qd], H)

        self._foot = {}
        self._J = {}
        self._Jdqd = {}
        self.ankle_columns = {}
        for foot, r in feet.items():
            J = r.jacobian(qv)
            Jdot_qd = (J * qdv).jacobian(qv) * qdv
            self._foot[foot] = _lambdify([q], r)
            self._J[foot] = _lambdify([q], J)
            self._Jdqd[foot] = _lambdify([q, qd], Jdot_qd)
            grad = sp.Matrix([lower[foot]]).jacobian(qv)
            self.ankle_columns[foot] = np.array([float(g) for g in grad], dtype=float)

        D = np.zeros((n, len(self.joints)))
        for j, joint in enumerate(self.joints):
            for i, coeff in joint_map[joint].items():
                D[i, j] = coeff
        self.joint_columns = D

    # ------------------------------------------------------------------ kinematics
    def foot_position(self, q, foot):
        """Foot point ``(x, z)`` of ``foot`` ("rear" or "front")."""
        return np.asarray(self._foot[foot](np.asarray(q, float)), dtype=float).reshape(2)

    def foot_jacobian(self, q, foot):
        """Foot point Jacobian ``d foot / d q``, shape ``(2, n)``."""
        return np.asarray(self._J[foot](np.asarray(q, float)), dtype=float).reshape(2, self.n)

    def foot_jacobian_dot_times_qd(self, q, qd, foot):
        """``Jdot(q, qd) qd`` of the foot point, shape ``(2,)``."""
        out = self._Jdqd[foot](np.asarray(q, float), np.asarray(qd, float))
        return np.asarray(out, dtype=float).reshape(2)

    def com(self, q):
        """Whole-body centre of mass ``(x, z)``."""
        return np.asarray(self._com(np.asarray(q, float)), dtype=float).reshape(2)

    def com_velocity(self, q, qd):
        """Whole-body centre-of-mass velocity, shape ``(2,)``."""
        out = self._com_vel(np.asarray(q, float), np.asarray(qd, float))
        return np.asarray(out, dtype=float).reshape(2)

    def angular_momentum(self, q, qd):
        """Angular momentum about the whole-body centre of mass (CCW positive)."""
        return float(self._H(np.asarray(q, float), np.asarray(qd, float)))

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q):
        """Joint-space mass matrix ``M(q)``, shape ``(n, n)``."""
        return np.asarray(self._M(np.asarray(q, float)), dtype=float).reshape(self.n, self.n)

    def bias(self, q, qd):
        """Coriolis, centrifugal and gravity terms so that ``M qdd + bias = Q``."""
        out = self._bias(np.asarray(q, float), np.asarray(qd, float))
        return np.asarray(out, dtype=float).reshape(self.n)

    def kinetic_energy(self, q, qd):
        """Kinetic energy ``T(q, qd)`` in J."""
        return float(self._T(np.asarray(q, float), np.asarray(qd, float)))

    def potential_energy(self, q):
        """Gravitational potential energy ``sum m_i g z_i = m_total g z_com`` in J."""
        return float(self._V(np.asarray(q, float)))

    def generalized_torques(self, torques=None):
        """Generalized force ``Q`` of a dictionary of joint torques.

        Parameters
        ----------
        torques : dict or None
            ``{joint: torque in N m}``; missing joints are zero.

        Returns
        -------
        numpy.ndarray
            ``(n,)`` generalized force.
        """
        Q = np.zeros(self.n)
        if not torques:
            return Q
        for joint, value in torques.items():
            if joint not in self.joints:
                raise KeyError(f"model {self.name!r} has no joint {joint!r}")
            Q += self.joint_columns[:, self.joints.index(joint)] * float(value)
        return Q

    def flight_acceleration(self, q, qd, torques=None):
        """Accelerations in flight, solving ``M qdd = Q - bias``."""
        rhs = self.generalized_torques(torques) - self.bias(q, qd)
        return np.linalg.solve(self.mass_matrix(q), rhs)

    def stance_acceleration(self, q, qd, foot, torques=None):
        """Accelerations and ground force with ``foot`` pinned to the ground.

        Solves the KKT system
        ``[[M, -J^T], [J, 0]] [qdd; F] = [Q - bias; -Jdot qd]``.

        Returns
        -------
        qdd : numpy.ndarray
            ``(n,)`` accelerations.
        force : numpy.ndarray
            ``(2,)`` force ``(Fx, Fz)`` the ground exerts on the foot (Fz > 0
            compressive).
        """
        n = self.n
        M = self.mass_matrix(q)
        J = self.foot_jacobian(q, foot)
        K = np.zeros((n + 2, n + 2))
        K[:n, :n] = M
        K[:n, n:] = -J.T
        K[n:, :n] = J
        rhs = np.concatenate(
            [
                self.generalized_torques(torques) - self.bias(q, qd),
                -self.foot_jacobian_dot_times_qd(q, qd, foot),
            ]
        )
        sol = np.linalg.solve(K, rhs)
        return sol[:n], sol[n:]

    # ------------------------------------------------------------------ impulses
    def transition_impulses(self, q, dqd, foot=None):
        """Impulses that produce the velocity jump ``dqd`` at configuration ``q``.

        With a stance ``foot`` the square system
        ``M dqd = D_G I_G + J^T I_F + ankle_col I_A`` is solved exactly; with
        ``foot=None`` only the joint columns act and the system is solved in the
        least-squares sense.

        Returns
        -------
        joints : dict
            ``{joint: impulse in N m s}``.
        force : numpy.ndarray or None
            ``(2,)`` ground force impulse on the foot, or None in flight.
        ankle : float or None
            Ankle torque impulse (CCW on the lower leg), or None in flight.
        """
        b = self.mass_matrix(q) @ np.asarray(dqd, float)
        nj = len(self.joints)
        if foot is None:
            sol = np.linalg.lstsq(self.joint_columns, b, rcond=None)[0]
            return dict(zip(self.joints, sol.tolist(), strict=True)), None, None
        A_mat = np.column_stack([self.joint_columns, self.foot_jacobian(q, foot).T, self.ankle_columns[foot]])
        sol = np.linalg.solve(A_mat, b)
        return dict(zip(self.joints, sol[:nj].tolist(), strict=True)), sol[nj : nj + 2], float(sol[nj + 2])

    def touchdown(self, q, qd, foot):
        """Velocities after a plastic impact of ``foot`` with the ground.

        ``qd+ = qd - M^-1 J^T (J M^-1 J^T)^-1 J qd``.
        """
        qd = np.asarray(qd, float)
        M = self.mass_matrix(q)
        J = self.foot_jacobian(q, foot)
        MinvJT = np.linalg.solve(M, J.T)
        lam = np.linalg.solve(J @ MinvJT, J @ qd)
        return qd - MinvJT @ lam


@functools.cache
def get_model(name, torso_half_inertia=I_TORSO_HALF):
    """Return the (cached) :class:`ReferenceModel` called ``name``.

    Parameters
    ----------
    name : {"rigid", "articulated"}
        Model name.
    torso_half_inertia : float, optional
        Articulated torso-half inertia about its centre of mass (kg m^2).

    Returns
    -------
    ReferenceModel
        The reference model; the symbolic build runs once per name.
    """
    return ReferenceModel(name, torso_half_inertia)
