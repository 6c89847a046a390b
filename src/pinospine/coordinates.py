"""The map between Pinocchio's coordinates and the thesis coordinates (CONVENTIONS §1-2,
i.e. ``docs/conventions.md``).

Inside, a model is a Pinocchio tree loaded from URDF in the x-z plane. Its planar root is
added at load time as three 1-DoF joints, ``root_x`` (prismatic x), ``root_z`` (prismatic z)
and ``root_pitch`` (revolute +y), not as one ``JointModelComposite(PX, PZ, RY)``
(``urdf_reading._with_planar_root`` says why). Every revolute axis, the root pitch's included, is
along +y, so Pinocchio's angles are *clockwise* positive in the x-right / z-up drawing, and
its leg joints measure the relative angle of a segment with respect to its parent. The
thesis coordinates are counter-clockwise positive and the leg angles are absolute with
respect to the torso segment the leg hangs from. Both are linear in each other, with a
constant matrix ``P``::

    q_pin = P @ q_thesis          v_pin = P @ qd_thesis
    tau_thesis = P.T @ tau_pin    (generalized forces, by virtual work)
    M_thesis = P.T @ M_pin @ P

This module is the only place that knows the rows of ``P``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Thesis coordinate names per model kind (CONVENTIONS §1).
COORDINATES: dict[str, tuple[str, ...]] = {
    "rigid": ("x", "z", "theta", "alpha1", "alpha2", "alpha3", "alpha4"),
    "articulated": ("x", "z", "theta1", "theta2", "alpha1", "alpha2", "alpha3", "alpha4"),
}

#: Public joint names per model kind (CONVENTIONS §2), in this order everywhere.
JOINTS: dict[str, tuple[str, ...]] = {
    "rigid": ("knee_rear", "hip_rear", "hip_front", "knee_front"),
    "articulated": ("knee_rear", "hip_rear", "hip_front", "knee_front", "spine"),
}

FEET: tuple[str, str] = ("rear", "front")

# Pinocchio coordinate = sum(coefficient * thesis coordinate). Each joint's row is minus the
# thesis relative angle it drives (CONVENTIONS §2): knee_rear drives alpha1 - alpha2, etc.
_ROWS: dict[str, dict[str, dict[str, float]]] = {
    "rigid": {
        "root_x": {"x": 1.0},
        "root_z": {"z": 1.0},
        "root_pitch": {"theta": -1.0},
        "hip_rear": {"alpha2": -1.0},
        "knee_rear": {"alpha1": -1.0, "alpha2": 1.0},
        "hip_front": {"alpha3": -1.0},
        "knee_front": {"alpha4": -1.0, "alpha3": 1.0},
    },
    "articulated": {
        "root_x": {"x": 1.0},
        "root_z": {"z": 1.0},
        "root_pitch": {"theta1": -1.0},
        "spine": {"theta2": -1.0, "theta1": 1.0},
        "hip_rear": {"alpha2": -1.0},
        "knee_rear": {"alpha1": -1.0, "alpha2": 1.0},
        "hip_front": {"alpha3": -1.0},
        "knee_front": {"alpha4": -1.0, "alpha3": 1.0},
    },
}


@dataclass(frozen=True, eq=False)
class CoordinateMap:
    """Constant linear map between Pinocchio and thesis coordinates of one model.

    Attributes
    ----------
    P, P_inv : (n, n) arrays
        ``q_pin = P @ q_thesis`` and its inverse (the same for velocities and accelerations).
    joint_index : dict
        Index in Pinocchio's ``v`` of each public joint.
    joint_columns : (n, n_joints) array
        Column ``j`` is the thesis generalized force of a unit torque on joint ``j`` with the
        sign of CONVENTIONS §2 (``-P[joint_index[j]]``, since Pinocchio's joint angle is minus
        the thesis relative angle).
    """

    kind: str
    coordinates: tuple[str, ...]
    joints: tuple[str, ...]
    P: np.ndarray
    P_inv: np.ndarray
    joint_index: dict[str, int]
    joint_columns: np.ndarray

    def to_pin(self, x: np.ndarray) -> np.ndarray:
        """Thesis coordinates (or velocities, accelerations) to Pinocchio's."""
        return self.P @ x

    def from_pin(self, x: np.ndarray) -> np.ndarray:
        """Pinocchio coordinates (or velocities, accelerations) to the thesis'."""
        return self.P_inv @ x

    def pin_torque(self, torques: dict[str, float]) -> np.ndarray:
        """Pinocchio joint-torque vector for public joint torques ``{joint: N*m}``."""
        tau = np.zeros(self.P.shape[0])
        for joint, g in torques.items():
            tau[self.joint_index[joint]] -= g  # Pinocchio angle = -thesis relative angle
        return tau


def build_map(kind: str, pin_names_by_v_index: list[str]) -> CoordinateMap:
    """Build the map of model ``kind`` from the name of each of Pinocchio's velocity slots.

    ``pin_names_by_v_index[i]`` is ``root_x``, ``root_z``, ``root_pitch`` for the planar root
    and the URDF joint name otherwise.
    """
    coords = COORDINATES[kind]
    rows = _ROWS[kind]
    n = len(coords)
    if sorted(pin_names_by_v_index) != sorted(rows):
        raise ValueError(f"Pinocchio model has slots {pin_names_by_v_index}, expected {sorted(rows)}")
    P = np.zeros((n, n))
    for i, name in enumerate(pin_names_by_v_index):
        for coord, c in rows[name].items():
            P[i, coords.index(coord)] = c
    P_inv = np.linalg.inv(P)
    P_inv[np.abs(P_inv) < 1e-15] = 0.0
    P_inv = np.round(P_inv)  # P is unimodular with entries 0, +-1: so is its inverse
    joints = JOINTS[kind]
    joint_index = {j: pin_names_by_v_index.index(j) for j in joints}
    cols = np.stack([-P[joint_index[j]] for j in joints], axis=1)
    for arr in (P, P_inv, cols):
        arr.setflags(write=False)
    return CoordinateMap(kind, coords, joints, P, P_inv, joint_index, cols)
