"""Planar rigid and articulated quadruped models on Pinocchio, in thesis coordinates.

``load_model("rigid")`` / ``load_model("articulated")`` load the URDFs shipped with the
package (``urdf/`` in the repository) with a planar root ``(x, z, pitch)`` added at load
time, and return a :class:`QuadrupedModel` whose methods take and return the thesis
coordinates of CONVENTIONS §1 (``docs/conventions.md``: SI units, radians, angles
counter-clockwise positive). All dynamics are Pinocchio's: CRBA, ABA, the KKT contact
dynamics for a pinned foot, impulse dynamics for a plastic touchdown, frame Jacobians.
``Model``/``Data`` are built once per model and reused by every call, and so are the
constant coordinate-map matrices and small work buffers of the public methods' fast paths
(one ``ndarray.dot`` per vector argument maps it and checks it; docs/performance.md, "The
model API's own cost"; :mod:`pinospine.model_fast_paths`): a model, like its ``Data``, serves
one thread at a time. The torque mapping variants are :mod:`pinospine.torque_mapping`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from . import _checks
from ._records import quick_init
from .coordinates import COORDINATES, FEET, JOINTS, CoordinateMap, build_map
from .errors import ImpulseError, ModelError
from .model_fast_paths import _solve, _to_pin, init_compiled_calls, init_fast_paths
from .torque_mapping import model_for, with_torque_mapping  # noqa: F401 (model_for re-exported)
from .urdf_reading import (  # noqa: F401 (BUILTIN_MODELS, urdf_path re-exported)
    BUILTIN_MODELS,
    ROOT_JOINTS,
    check_planar,
    urdf_path,
)

GRAVITY = 9.81  # m/s^2, along -z (CONVENTIONS §1)
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_XZ = [0, 2]  # rows of a 3-D vector that live in the sagittal plane
_XZ_INDEX = np.array(_XZ)  # the same as an index array: v[_XZ_INDEX] is a fresh (2,) array, the cheapest copy
_FOOT_INDEX = {"rear": 0, "front": 1}  # a foot's index in the compiled calls (model_fast_paths.init_compiled_calls)
_isfinite = math.isfinite

@quick_init
@dataclass(frozen=True)
class TransitionImpulses:
    """Impulses that produce a velocity jump (CONVENTIONS §2).

    Attributes
    ----------
    joints : dict
        ``{joint: N*m*s}`` joint torque impulses, thesis sign.
    force : ndarray or None
        ``[Fx, Fz]`` (N*s) impulse the ground exerts on the stance foot, world frame; ``None``
        at mid-flight.
    ankle : float or None
        Ankle torque impulse (N*m*s) on the stance lower leg, counter-clockwise positive;
        ``None`` at mid-flight.
    momentum_residual : ndarray
        Mid-flight only: ``[dPx, dPz, dL]`` (kg*m/s, kg*m/s, kg*m^2/s), the change of linear
        momentum and of angular momentum about the centre of mass that joint impulses cannot
        produce. Zero at a stance transition (the system there is square).
    """

    joints: dict[str, float]
    force: np.ndarray | None
    ankle: float | None
    momentum_residual: np.ndarray


@dataclass(frozen=True, eq=False)
class _Jump:
    """One velocity jump as the gait reads it (:meth:`QuadrupedModel._jump`)."""

    impulses: TransitionImpulses
    columns: np.ndarray
    foot_before: np.ndarray | None
    foot_after: np.ndarray | None
    kinetic_before: float  # J
    kinetic_after: float
    q_pin: np.ndarray  # the configuration and both velocities in Pinocchio's coordinates
    v_before: np.ndarray
    v_after: np.ndarray


class QuadrupedModel:
    """A planar virtual-leg quadruped in thesis coordinates.

    Do not construct directly; use :func:`load_model`.

    Attributes
    ----------
    kind : str
        ``"rigid"`` or ``"articulated"``: which coordinate set of CONVENTIONS §1 it uses.
    name : str
        ``"rigid"``, ``"articulated"`` or the name of a derived / user model.
    coordinates : tuple of str
        Thesis coordinate names, e.g. ``("x", "z", "theta", "alpha1", ...)``.
    joints : tuple of str
        Public joint names (CONVENTIONS §2).
    total_mass : float
        kg.
    pin_model, pin_data : pinocchio.Model, pinocchio.Data
        The flight model (planar root) and its workspace, built once.
    cmap : CoordinateMap
        The constant thesis <-> Pinocchio map.
    """

    def __init__(self, pin_model: pin.Model, name: str, source: str, visual_model=None):
        self.pin_model = pin_model
        self.pin_data = pin_model.createData()
        self.name = name
        self.source = source
        self.visual_model = visual_model
        names = list(pin_model.names)
        self.kind = "articulated" if "spine" in names else "rigid"
        required = set(JOINTS[self.kind])
        missing = sorted(required - set(names))
        if missing:
            raise ModelError(f"model {name!r}: missing joint(s) {', '.join(missing)}; a pinospine URDF needs "
                             f"joints {', '.join(JOINTS[self.kind])}")
        for foot in FEET:
            if not pin_model.existFrame(f"foot_{foot}"):
                raise ModelError(f"model {name!r}: missing frame 'foot_{foot}' (the {foot} foot point)")
        if tuple(names[1:4]) != ROOT_JOINTS:
            raise ModelError(f"model {name!r}: expected the planar root joints {ROOT_JOINTS} first")
        self.root_joint = 3  # the joint that carries the torso (rear torso half)
        extra = [n for n in names[4:] if n not in required]
        if extra:
            raise ModelError(f"model {name!r}: unexpected joint(s) {', '.join(extra)}; expected exactly "
                             f"{', '.join(JOINTS[self.kind])} below the torso")
        by_v = {}
        for jid in range(1, pin_model.njoints):
            if pin_model.joints[jid].nv != 1 or pin_model.joints[jid].nq != 1:
                raise ModelError(f"model {name!r}: joint {names[jid]!r} must be revolute (nq = nv = 1)")
            by_v[pin_model.joints[jid].idx_v] = names[jid]
        check_planar(pin_model, source)  # the planar chain the API promises, physical bodies
        slots = [by_v[i] for i in range(pin_model.nv)]
        self.cmap: CoordinateMap = build_map(self.kind, slots)
        self.coordinates: tuple[str, ...] = COORDINATES[self.kind]
        self.joints: tuple[str, ...] = JOINTS[self.kind]
        self.n = pin_model.nv
        self.total_mass = float(sum(inertia.mass for inertia in pin_model.inertias))
        self.foot_frame = {f: pin_model.getFrameId(f"foot_{f}") for f in FEET}
        self.foot_joint = {f: pin_model.frames[self.foot_frame[f]].parentJoint for f in FEET}
        # body name carried by each joint (the URDF child link of that joint)
        self.body_names: dict[int, str] = {}
        for frame in pin_model.frames:
            if frame.type == pin.FrameType.BODY and frame.parentJoint not in self.body_names:
                if pin_model.inertias[frame.parentJoint].mass > 0:
                    self.body_names[frame.parentJoint] = frame.name
        self._P = self.cmap.P
        self._Pinv = self.cmap.P_inv
        self._zero = np.zeros(self.n)
        self._lower = np.tril_indices(self.n, -1)
        init_fast_paths(self)
        # the torque mapping (pinospine.formulation): "physical", or "dissertation" on a variant
        # made by with_torque_mapping; the stance transitions' joint columns and the extra
        # generalized force a joint torque puts on the torso angle under that mapping
        self.torque_mapping = "physical"
        self.physical_model = self
        self._stance_joint_columns = self.cmap.joint_columns
        self._columns_t = self._columns_template()
        self._torso_extra: dict[str, np.ndarray] = {}
        init_compiled_calls(self)  # self._calls: the public calls in C++, or None (model_fast_paths)

    def __getstate__(self) -> dict:  # the compiled calls do not pickle: rebuilt where unpickled
        state = self.__dict__.copy()
        state["_calls"] = None
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        init_compiled_calls(self)

    def __copy__(self) -> QuadrupedModel:  # shares the compiled calls (a torque-mapping variant,
        # whose stance columns differ, builds its own: torque_mapping.with_torque_mapping)
        twin = object.__new__(type(self))
        twin.__dict__.update(self.__dict__)
        return twin

    def _columns_template(self) -> np.ndarray:
        """(n, n) C-ordered work array whose row k is column k of :meth:`impulse_columns` with
        a foot: the stance joint columns filled in, the foot's three rows written per call."""
        cols_t = np.zeros((self.n, self.n))
        cols_t[:len(self.joints)] = np.asarray(self._stance_joint_columns).T
        return cols_t

    # ------------------------------------------------------------------ input helpers
    def _q(self, q, name: str = "q") -> np.ndarray:
        return self._P @ _checks.vector(name, q, self.n)

    def _foot(self, foot) -> str:
        return _checks.choice("foot", foot, FEET)

    def _tau(self, torques) -> np.ndarray:
        """Pinocchio torque vector (a fresh array) of checked joint torques ``{joint: N*m}``."""
        if type(torques) is dict:  # the common case in one pass: the same values as pin_torque
            tau, slot = [0.0] * self.n, self._joint_slot
            try:
                for joint, g in torques.items():
                    g = float(g)
                    if not _isfinite(g):
                        raise ValueError(joint)
                    tau[slot[joint]] -= g  # Pinocchio angle = -thesis relative angle
            except (KeyError, TypeError, ValueError):
                _checks.torques("torques", torques, self.joints)  # raises naming the entry
            else:
                return np.array(tau)
        return self.cmap.pin_torque(_checks.torques("torques", torques, self.joints))

    def torque_vector(self, torques=None) -> np.ndarray:
        """Thesis generalized-force vector (n,) of joint torques ``{joint: N*m}`` (with the
        dissertation's torque mapping, the hip torques also act with -G on the torso angle)."""
        tau = self._P.T @ self._tau(torques)
        if self._torso_extra and torques:
            for j, g in torques.items():
                extra = self._torso_extra.get(j)
                if extra is not None:
                    tau = tau + g * extra
        return tau

    # ------------------------------------------------------------------ kinematics
    def feet(self, q) -> dict[str, np.ndarray]:
        """Foot points ``{"rear": [x, z], "front": [x, z]}`` (m, world) at configuration ``q``."""
        calls = self._calls
        if calls is not None:
            try:
                return calls.feet(q)
            except (TypeError, ValueError):
                pass  # not a finite float vector of length n: the checked path below raises
        n, buf = self.n, self._buf[0]
        _to_pin(self._Pe, q, buf, "q", n)
        m, d, frame = self.pin_model, self.pin_data, self.foot_frame
        pin.forwardKinematics(m, d, self._bufn[0])
        return {"rear": pin.updateFramePlacement(m, d, frame["rear"]).translation[_XZ_INDEX],
                "front": pin.updateFramePlacement(m, d, frame["front"]).translation[_XZ_INDEX]}

    def _foot_point(self, q: np.ndarray, foot: str) -> np.ndarray:
        """One foot point ``[x, z]`` (m) at a checked thesis ``q`` (hot path: no argument checks)."""
        m, d = self.pin_model, self.pin_data
        pin.forwardKinematics(m, d, self._P @ q)
        return pin.updateFramePlacement(m, d, self.foot_frame[foot]).translation[_XZ_INDEX]

    def _com_and_feet(self, q: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Centre of mass and both foot points at a checked thesis ``q`` (one kinematics pass)."""
        m, d = self.pin_model, self.pin_data
        c = pin.centerOfMass(m, d, self._P @ q)[_XZ_INDEX]  # also places every joint (data.oMi)
        return c, {f: pin.updateFramePlacement(m, d, self.foot_frame[f]).translation[_XZ_INDEX] for f in FEET}

    def feet_along(self, Q: np.ndarray) -> dict[str, np.ndarray]:
        """Foot points along a trajectory: ``{"rear": (k, 2), "front": (k, 2)}`` (m, world) for
        configurations ``Q`` (k, n) in thesis coordinates (one lean Pinocchio loop)."""
        Q = np.asarray(Q, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != self.n or not np.all(np.isfinite(Q)):
            raise _checks.PinospineError(f"Q must be a finite (k, {self.n}) array, got shape {Q.shape}")
        m, d = self.pin_model, self.pin_data
        out = {f: np.empty((len(Q), 2)) for f in FEET}
        fr, ff = self.foot_frame["rear"], self.foot_frame["front"]
        for i, qp in enumerate(Q @ self._P.T):
            pin.forwardKinematics(m, d, qp)
            out["rear"][i] = pin.updateFramePlacement(m, d, fr).translation[_XZ]
            out["front"][i] = pin.updateFramePlacement(m, d, ff).translation[_XZ]
        return out

    def points(self, q) -> dict[str, np.ndarray]:
        """Every named point ``{name: [x, z]}``: joints (``hip_rear``, ``knee_rear``, ...,
        ``spine``), feet (``foot_rear``, ``foot_front``), ``base`` (the (x, z) of q)."""
        qp = self._q(q)
        m, d = self.pin_model, self.pin_data
        pin.framesForwardKinematics(m, d, qp)
        out = {"base": d.oMi[self.root_joint].translation[_XZ].copy()}
        for jid in range(self.root_joint + 1, m.njoints):
            out[m.names[jid]] = d.oMi[jid].translation[_XZ].copy()
        for f in FEET:
            out[f"foot_{f}"] = d.oMf[self.foot_frame[f]].translation[_XZ].copy()
        return out

    def com(self, q) -> np.ndarray:
        """Centre of mass ``[x, z]`` (m, world)."""
        calls = self._calls
        if calls is not None:
            try:
                return calls.com(q)
            except (TypeError, ValueError):
                pass  # the checked path below raises as always
        _to_pin(self._Pe, q, self._buf[0], "q", self.n)
        return pin.centerOfMass(self.pin_model, self.pin_data, self._bufn[0])[_XZ_INDEX]

    def com_velocity(self, q, qd) -> np.ndarray:
        """Velocity of the centre of mass ``[vx, vz]`` (m/s, world)."""
        qp = self._q(q)
        vp = self._q(qd, "qd")
        pin.centerOfMass(self.pin_model, self.pin_data, qp, vp)
        return self.pin_data.vcom[0][_XZ].copy()

    def foot_jacobian(self, q, foot) -> np.ndarray:
        """(2, n) Jacobian of the foot point (world x, z) with respect to the thesis velocities."""
        return self._foot_jacobian_pin(self._q(q), self._foot(foot)) @ self._P

    def _foot_jacobian_pin(self, qp: np.ndarray, foot: str) -> np.ndarray:
        m, d = self.pin_model, self.pin_data
        return pin.computeFrameJacobian(m, d, qp, self.foot_frame[foot], _LWA)[0:3:2]  # a view of a fresh array

    def foot_velocity(self, q, qd, foot) -> np.ndarray:
        """Velocity ``[vx, vz]`` (m/s, world) of a foot point."""
        return self.foot_jacobian(q, foot) @ _checks.vector("qd", qd, self.n)

    def _ankle_column_pin(self, foot: str) -> np.ndarray:
        """Pinocchio generalized force of a unit counter-clockwise torque on the stance lower
        leg (needs joint Jacobians at the current configuration)."""
        J = pin.getJointJacobian(self.pin_model, self.pin_data, self.foot_joint[foot], _LWA)
        return -J[4]  # counter-clockwise = -(rotation about +y)

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q) -> np.ndarray:
        """Mass matrix (n, n) in thesis coordinates (kg, kg*m, kg*m^2)."""
        calls = self._calls
        if calls is not None:
            try:
                return calls.mass_matrix(q)
            except (TypeError, ValueError):
                pass  # the checked path below raises as always
        _to_pin(self._Pe, q, self._buf[0], "q", self.n)
        M = pin.crba(self.pin_model, self.pin_data, self._bufn[0])  # a fresh array
        if not self._crba_full:  # pragma: no cover - pin's binding symmetrises (checked per model)
            M[self._lower] = M.T[self._lower]
        return self._PT.dot(M).dot(self._P)

    def flight_acceleration(self, q, qd, torques=None) -> np.ndarray:
        """Accelerations (n,) in flight: gravity plus optional joint torques ``{joint: N*m}``."""
        calls = self._calls
        if calls is not None:
            try:  # a bad torque too (PinospineError): the checked path then checks q, qd first
                tau = self._tau0 if torques is None else self._tau(torques)
                return calls.flight_acceleration(q, qd, tau)
            except (TypeError, ValueError):
                pass  # the checked path below raises as always
        n, Pe, buf, bufn = self.n, self._Pe, self._buf, self._bufn
        _to_pin(Pe, q, buf[0], "q", n)
        _to_pin(Pe, qd, buf[1], "qd", n)
        tau = self._tau0 if torques is None else self._tau(torques)
        return self._Pinv.dot(pin.aba(self.pin_model, self.pin_data, bufn[0], bufn[1], tau))

    def stance_acceleration(self, q, qd, foot, torques=None) -> tuple[np.ndarray, np.ndarray]:
        """Accelerations with ``foot`` pinned to the ground, and the ground force on it.

        ``qd`` must give the stance foot zero velocity (misuse beyond 1e-3 m/s raises). The pin is two
        holonomic constraints on the foot point, solved by Pinocchio's KKT contact dynamics.

        Returns
        -------
        qdd : (n,) ndarray
        ground_force : (2,) ndarray
            ``[Fx, Fz]`` (N) the ground exerts on the foot, world frame; ``Fz > 0`` compressive.
        """
        if foot not in FEET:
            self._foot(foot)  # raises
        calls = self._calls
        if calls is not None:
            try:  # a bad torque too, as in flight_acceleration
                tau = self._tau0 if torques is None else self._tau(torques)
                qdd, force, (vx, vz) = calls.stance_acceleration(q, qd, _FOOT_INDEX[foot], tau)
            except (TypeError, ValueError):
                pass  # the checked path below raises as always
            else:
                if abs(vx) > 1e-3 or abs(vz) > 1e-3:
                    raise _checks.PinospineError(f"qd moves the pinned {foot} foot at {[vx, vz]} m/s; a stance "
                                                 "velocity must give the stance foot zero velocity")
                return qdd, force
        n, Pe, buf = self.n, self._Pe, self._buf
        _to_pin(Pe, q, buf[0], "q", n)
        _to_pin(Pe, qd, buf[1], "qd", n)
        qp, vp = self._bufn[0], self._bufn[1]
        tau = self._tau0 if torques is None else self._tau(torques)
        m, d = self.pin_model, self.pin_data
        frame = self.foot_frame[foot]
        J = pin.computeFrameJacobian(m, d, qp, frame, _LWA)[0:3:2]  # a view of a fresh (6, n) array
        vx, vz = J.dot(vp).tolist()
        if abs(vx) > 1e-3 or abs(vz) > 1e-3:  # misuse; integrators' probes may sit slightly off the constraint
            raise _checks.PinospineError(f"qd moves the pinned {foot} foot at {[vx, vz]} m/s; a stance "
                                         "velocity must give the stance foot zero velocity")
        pin.forwardKinematics(m, d, qp, vp, self._zero)
        acc = pin.getFrameClassicalAcceleration(m, d, frame, _LWA)  # kept: .linear is a view into it
        a = pin.forwardDynamics(m, d, qp, vp, tau, J, acc.linear[0:3:2], 0.0)
        return self._Pinv.dot(a), d.lambda_c.copy()  # lambda_c: a view into Data

    def kinetic_energy(self, q, qd) -> float:
        """Kinetic energy (J)."""
        calls = self._calls
        if calls is not None:
            try:
                return calls.kinetic_energy(q, qd)
            except (TypeError, ValueError):
                pass  # the checked path below raises as always
        n, Pe, buf, bufn = self.n, self._Pe, self._buf, self._bufn
        _to_pin(Pe, q, buf[0], "q", n)
        _to_pin(Pe, qd, buf[1], "qd", n)
        return pin.computeKineticEnergy(self.pin_model, self.pin_data, bufn[0], bufn[1])  # a float

    def potential_energy(self, q) -> float:
        """Gravitational potential energy ``M g z_com`` (J), zero at ground level (z = 0)."""
        return float(pin.computePotentialEnergy(self.pin_model, self.pin_data, self._q(q)))

    def kinetic_energy_by_body(self, q, qd) -> dict[str, tuple[float, float]]:
        """Kinetic energy of every body ``{body: (translational, rotational)}`` (J)."""
        return self._energy_by_body(self._q(q), self._q(qd, "qd"))

    def _momentum(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """:meth:`momentum` of checked thesis vectors (hot path: no argument checks)."""
        return self._momentum_pin(self._P @ q, self._P @ qd)

    def _momentum_pin(self, qp: np.ndarray, vp: np.ndarray) -> np.ndarray:
        """:meth:`momentum` of Pinocchio-coordinate vectors."""
        h = pin.computeCentroidalMomentum(self.pin_model, self.pin_data, qp, vp)
        return np.array([h.linear[0], h.linear[2], -h.angular[1]])

    def _kinetic_energy(self, q: np.ndarray, qd: np.ndarray) -> float:
        """:meth:`kinetic_energy` of checked thesis vectors (hot path: no argument checks)."""
        return float(pin.computeKineticEnergy(self.pin_model, self.pin_data, self._P @ q, self._P @ qd))

    def momentum(self, q, qd) -> np.ndarray:
        """``[Px, Pz, L]``: linear momentum (kg*m/s) and angular momentum about the centre of mass
        (kg*m^2/s, counter-clockwise positive)."""
        return self._momentum_pin(self._q(q), self._q(qd, "qd"))

    # ------------------------------------------------------------------ impulses
    def transition_impulses(self, q, qd_before, qd_after, foot=None, tolerance: float = 1e-8
                            ) -> TransitionImpulses:
        """Impulses that take the velocity from ``qd_before`` to ``qd_after`` at ``q``.

        With ``foot`` (``"rear"`` or ``"front"``) the joint torque impulses, the foot's force
        impulse and its ankle impulse (n unknowns) follow uniquely from
        ``M(q) (qd_after - qd_before)``. With ``foot=None`` (mid-flight) only joint impulses
        act: a jump that changes the linear momentum or the angular momentum about the centre
        of mass by more than ``tolerance`` (kg*m/s, kg*m^2/s) raises :class:`ImpulseError`;
        below it the least-squares joint impulses are returned with the residual.
        """
        calls = self._calls
        if calls is not None and (foot is None or foot in FEET):
            try:
                joints, force, ankle, dh = calls.transition_impulses(q, qd_before, qd_after,
                                                                     -1 if foot is None else _FOOT_INDEX[foot])
            except (TypeError, ValueError):
                pass  # the checked path below raises as always
            else:
                if foot is None:
                    self._check_midflight(dh, tolerance)
                return TransitionImpulses(joints, force, ankle, dh)
        # the lean form of _jump (the reference, which the gait's kernels are tested against):
        # the same operations on the same values, less what only the gait reads
        n, Pe, buf, bufn = self.n, self._Pe, self._buf, self._bufn
        _to_pin(Pe, q, buf[0], "q", n)
        _to_pin(Pe, qd_before, buf[1], "qd_before", n)
        _to_pin(Pe, qd_after, buf[2], "qd_after", n)
        if foot is not None and foot not in FEET:
            self._foot(foot)  # raises
        m, d, joints = self.pin_model, self.pin_data, self.joints
        qp, vb, va = bufn
        M = pin.crba(m, d, qp)
        if not self._crba_full:  # pragma: no cover - pin's binding symmetrises (checked per model)
            M[self._lower] = M.T[self._lower]
        rhs = self._PT.dot(M.dot(va - vb))
        nj = len(joints)
        if foot is None:
            x = self._joint_lstsq.dot(rhs).tolist()
            hb = pin.computeCentroidalMomentum(m, d, qp, vb)  # Force objects: .vector (linear, angular) is
            ha = pin.computeCentroidalMomentum(m, d, qp, va)  # a view into each, so both are kept
            b, a = hb.vector, ha.vector
            dh = np.array([a[0] - b[0], a[2] - b[2], (-a[4]) - (-b[4])])  # as _momentum_pin(va) - _momentum_pin(vb)
            self._check_midflight(dh, tolerance)
            return TransitionImpulses(dict(zip(joints, x, strict=True)), None, None, dh)
        pin.computeJointJacobians(m, d, qp)
        pin.updateFramePlacements(m, d)
        cols_t = self._columns_t  # row k: column k of the square system (the joint rows are constant)
        P = self._P
        pin.getFrameJacobian(m, d, self.foot_frame[foot], _LWA)[0:3:2].dot(P, cols_t[nj:nj + 2])
        pin.getJointJacobian(m, d, self.foot_joint[foot], _LWA)[4].dot(self._negP, cols_t[nj + 2])  # the ankle
        sol, x = _solve(cols_t.T, rhs)
        return TransitionImpulses(dict(zip(joints, x[:nj], strict=True)), sol[nj:nj + 2].copy(), x[nj + 2],
                                  np.zeros(3))

    @staticmethod
    def _check_midflight(dh: np.ndarray, tolerance) -> None:
        """Raise :class:`ImpulseError` when a mid-flight momentum change ``dh`` (``[dPx, dPz,
        dL]``) exceeds ``tolerance`` (:meth:`transition_impulses`)."""
        dpx, dpz, dl = dh.tolist()
        if type(tolerance) is float or type(tolerance) is int:
            ok = abs(dpx) <= tolerance and abs(dpz) <= tolerance and abs(dl) <= tolerance
        else:  # anything else compares as it always did
            ok = np.all(np.abs(dh) <= tolerance)
        if not ok:
            raise ImpulseError(
                "joint impulses alone cannot produce this mid-flight jump: it changes the momenta by "
                f"dPx={dpx:.3e} kg*m/s, dPz={dpz:.3e} kg*m/s, dL={dl:.3e} kg*m^2/s (tolerance "
                f"{tolerance:g})")

    def _jump(self, q: np.ndarray, qd_b: np.ndarray, qd_a: np.ndarray, foot: str | None) -> _Jump:
        """Everything the gait reads at one velocity jump, from one pass over Pinocchio (inputs
        already checked: finite (n,) thesis vectors; ``foot`` a foot name or None).

        Impulses as :meth:`transition_impulses` (mid-flight: least squares, with the momentum
        residual, never raising); ``columns`` as :meth:`impulse_columns`; the stance foot's
        velocity before and after (m/s, world); every body's kinetic energy before and after
        as :meth:`kinetic_energy_by_body`.
        """
        P = self._P
        qp = P @ q
        m, d = self.pin_model, self.pin_data
        M = pin.crba(m, d, qp)
        M[self._lower] = M.T[self._lower]
        vb, va = P @ qd_b, P @ qd_a
        rhs = P.T @ (M @ (va - vb))
        nj = len(self.joints)
        if foot is None:
            cols = np.array(self.cmap.joint_columns)
            sol, *_ = np.linalg.lstsq(cols, rhs, rcond=None)
            dh = self._momentum_pin(qp, va) - self._momentum_pin(qp, vb)
            imp = TransitionImpulses(dict(zip(self.joints, map(float, sol), strict=True)), None, None, dh)
            foot_b = foot_a = None
        else:
            cols = self._impulse_columns(qp, foot)
            sol = np.linalg.solve(cols, rhs)
            imp = TransitionImpulses(dict(zip(self.joints, map(float, sol[:nj]), strict=True)),
                                     sol[nj:nj + 2].copy(), float(sol[nj + 2]), np.zeros(3))
            Jf = cols[:, nj:nj + 2].T  # the foot's (2, n) Jacobian in thesis coordinates
            foot_b, foot_a = Jf @ qd_b, Jf @ qd_a
        ke_b = float(pin.computeKineticEnergy(m, d, qp, vb))
        ke_a = float(pin.computeKineticEnergy(m, d, qp, va))
        return _Jump(imp, cols, foot_b, foot_a, ke_b, ke_a, qp, vb, va)

    def _energy_by_body(self, qp: np.ndarray, vp: np.ndarray) -> dict[str, tuple[float, float]]:
        m, d = self.pin_model, self.pin_data
        pin.forwardKinematics(m, d, qp, vp)
        out = {}
        for jid, body in self.body_names.items():
            inertia = m.inertias[jid]
            v = d.v[jid]
            w = v.angular
            rot = 0.5 * float(w @ (inertia.inertia @ w))  # about the body's centre of mass
            out[body] = (0.5 * inertia.vtiv(v) - rot, rot)  # total = translational of the COM + rotational
        return out

    def impulse_columns(self, q, foot=None) -> np.ndarray:
        """Generalized forces (thesis coordinates) of unit impulses at ``q``: one column per
        joint (CONVENTIONS §2 order), then, with ``foot``, the foot force ``Fx``, ``Fz`` and the
        ankle torque. ``columns @ impulses`` is the jump ``M(q) (qd+ - qd-)`` they produce."""
        if foot is None:
            _checks.vector("q", q, self.n)
            return np.array(self.cmap.joint_columns)
        return self._impulse_columns(self._q(q), self._foot(foot))

    def _impulse_columns(self, qp: np.ndarray, foot: str) -> np.ndarray:
        m, d = self.pin_model, self.pin_data
        pin.computeJointJacobians(m, d, qp)
        pin.updateFramePlacements(m, d)
        Jf = pin.getFrameJacobian(m, d, self.foot_frame[foot], _LWA)[_XZ] @ self._P
        ankle = self._ankle_column_pin(foot) @ self._P
        return np.column_stack([self._stance_joint_columns, Jf.T, ankle])

    def touchdown(self, q, qd, foot) -> np.ndarray:
        """Velocity after a passive, perfectly plastic impact of ``foot`` (no joint impulses).

        Pinocchio's impulse dynamics with restitution 0: afterwards the foot is at rest and
        the kinetic energy has not increased.
        """
        return self._touchdown(q, qd, foot)[0]

    def touchdown_with_impulse(self, q, qd, foot) -> tuple[np.ndarray, np.ndarray]:
        """Like :meth:`touchdown`, also returning the ground impulse ``[Fx, Fz]`` (N*s)."""
        v_after, d = self._touchdown(q, qd, foot)
        return v_after, d.impulse_c.copy()  # impulse_c: a view into Data

    def _touchdown(self, q, qd, foot):
        """``(qd after, Data)`` of :meth:`touchdown_with_impulse` (checks every argument)."""
        if foot not in FEET:
            self._foot(foot)  # raises
        n, Pe, buf = self.n, self._Pe, self._buf
        _to_pin(Pe, q, buf[0], "q", n)
        _to_pin(Pe, qd, buf[1], "qd", n)
        m, d = self.pin_model, self.pin_data
        qp = self._bufn[0]
        J = pin.computeFrameJacobian(m, d, qp, self.foot_frame[foot], _LWA)[0:3:2]  # a view of a fresh array
        return self._Pinv.dot(pin.impulseDynamics(m, d, qp, self._bufn[1], J, 0.0, 0.0)), d

    # ------------------------------------------------------------------ description
    def parameters(self) -> dict[str, dict[str, float]]:
        """Per body: mass (kg), rotational inertia about its centre of mass in the plane
        (kg*m^2) and centre-of-mass offset from its proximal joint (m)."""
        out = {}
        for jid, body in self.body_names.items():
            inertia = self.pin_model.inertias[jid]
            out[body] = {"mass": float(inertia.mass), "inertia": float(inertia.inertia[1, 1]),
                         "com_offset": float(math.hypot(inertia.lever[0], inertia.lever[2]))}
        return out

    def __repr__(self) -> str:
        return f"<QuadrupedModel {self.name!r} ({self.kind}, {self.n} DoF, {self.total_mass:g} kg)>"


# loading (load_model, model_from_urdf_string) lives in model_loading, which builds on the class
# above: imported last, re-exported here where every caller imports it from
from .model_loading import load_model, model_from_urdf_string  # noqa: E402, F401
