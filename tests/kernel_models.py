"""Test models: the 7-DoF floating planar bounder and fixed-base RY chains / trees."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

TORSO_MASS, TORSO_IYY = 15.0, 0.4625
SEG_MASS, SEG_IYY, SEG_LEN, SEG_COM = 2.25, 0.0173, 0.3, 0.15
HIP_X = 0.3


def _link(name: str, mass: float, com_z: float, iyy: float) -> str:
    return (f'<link name="{name}"><inertial><origin xyz="0 0 {com_z}"/><mass value="{mass}"/>'
            f'<inertia ixx="{iyy}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{iyy}"/>'
            "</inertial></link>")


def _joint(name: str, parent: str, child: str, xyz: str) -> str:
    return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}"/><axis xyz="0 1 0"/>'
            '<limit lower="-10" upper="10" effort="1000" velocity="100"/></joint>')


def bounder_urdf() -> str:
    """Torso (15 kg, I_yy 0.4625) with a front and a rear leg at x = +-0.3 m, each of two
    segments (thigh, shank: 2.25 kg, I_yy 0.0173, 0.3 m, COM at 0.15 m), revolute about +y."""
    parts = [_link("torso", TORSO_MASS, 0.0, TORSO_IYY)]
    for leg, x in (("front", HIP_X), ("rear", -HIP_X)):
        parts += [
            _link(f"{leg}_thigh", SEG_MASS, -SEG_COM, SEG_IYY),
            _link(f"{leg}_shank", SEG_MASS, -SEG_COM, SEG_IYY),
            _joint(f"{leg}_hip", "torso", f"{leg}_thigh", f"{x} 0 0"),
            _joint(f"{leg}_knee", f"{leg}_thigh", f"{leg}_shank", f"0 0 {-SEG_LEN}"),
        ]
    return '<robot name="bounder">' + "".join(parts) + "</robot>"


def planar_root() -> pin.JointModelComposite:
    root = pin.JointModelComposite(3)
    root.addJoint(pin.JointModelPX())
    root.addJoint(pin.JointModelPZ())
    root.addJoint(pin.JointModelRY())
    return root


def floating_bounder() -> pin.Model:
    """7 DoF: composite root (PX, PZ, RY) + 2 legs x (hip, knee)."""
    return pin.buildModelFromXML(bounder_urdf(), planar_root())


def chain_urdf(n: int = 5) -> str:
    parts = [_link("base", 1.0, 0.0, 0.01)]
    for k in range(n):
        parts.append(_link(f"l{k}", SEG_MASS * (1 + 0.3 * k), SEG_COM, SEG_IYY * (1 + 0.5 * k)))
        parts.append(_joint(f"j{k}", "base" if k == 0 else f"l{k - 1}", f"l{k}",
                            "0 0 0" if k == 0 else f"0 0 {SEG_LEN}"))
    return '<robot name="chain">' + "".join(parts) + "</robot>"


def fixed_chain(n: int = 5) -> pin.Model:
    """Fixed-base serial chain of n RY joints (a pinned-foot stance model's shape)."""
    return pin.buildModelFromXML(chain_urdf(n))


def stance_tree() -> pin.Model:
    """Fixed-base tree built in code (rear foot pinned): rear shank, rear thigh, torso, then the
    front thigh and shank branch -- exercises addJoint order, branching and non-trivial
    rotations/unaligned axes in model_spec."""
    m = pin.Model()
    m.name = "stance_tree"
    rot = pin.utils.rpyToMatrix(0.0, 0.3, 0.0)
    j1 = m.addJoint(0, pin.JointModelRY(), pin.SE3.Identity(), "rear_ankle")
    m.appendBodyToJoint(j1, pin.Inertia(SEG_MASS, np.array([0, 0, SEG_COM]),
                                        np.diag([SEG_IYY] * 3)), pin.SE3.Identity())
    j2 = m.addJoint(j1, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0, 0, SEG_LEN])), "rear_knee")
    m.appendBodyToJoint(j2, pin.Inertia(SEG_MASS, np.array([0, 0, SEG_COM]),
                                        np.diag([SEG_IYY] * 3)), pin.SE3.Identity())
    j3 = m.addJoint(j2, pin.JointModelRY(), pin.SE3(rot, np.array([0, 0, SEG_LEN])), "rear_hip")
    # torso plus a second body appended with an offset placement (merged inertia)
    m.appendBodyToJoint(j3, pin.Inertia(TORSO_MASS, np.array([HIP_X, 0, 0.02]),
                                        np.diag([0.05, TORSO_IYY, 0.4])), pin.SE3.Identity())
    m.appendBodyToJoint(j3, pin.Inertia(0.7, np.zeros(3), np.diag([1e-3] * 3)),
                        pin.SE3(rot, np.array([0.1, 0, 0.05])))
    j4 = m.addJoint(j3, pin.JointModelRevoluteUnaligned(np.array([0.0, 1.0, 0.0])),
                    pin.SE3(np.eye(3), np.array([2 * HIP_X, 0, 0])), "front_hip")
    m.appendBodyToJoint(j4, pin.Inertia(SEG_MASS, np.array([0, 0, -SEG_COM]),
                                        np.diag([SEG_IYY] * 3)), pin.SE3.Identity())
    j5 = m.addJoint(j4, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0, 0, -SEG_LEN])), "front_knee")
    m.appendBodyToJoint(j5, pin.Inertia(SEG_MASS, np.array([0, 0, -SEG_COM]),
                                        np.diag([SEG_IYY] * 3)), pin.SE3.Identity())
    # a prismatic branch off the torso (e.g. a tail slider) to have a second child of j3
    j6 = m.addJoint(j3, pin.JointModelPrismaticUnaligned(np.array([0.6, 0.0, 0.8])),
                    pin.SE3.Identity(), "slider")
    m.appendBodyToJoint(j6, pin.Inertia(0.5, np.array([0.0, 0, 0.1]), np.diag([1e-3] * 3)),
                        pin.SE3.Identity())
    m.armature = np.linspace(0.01, 0.06, m.nv)
    return m


def random_state(model: pin.Model, rng: np.random.Generator, scale: float = 1.0):
    n = model.nv
    return (scale * rng.standard_normal(n), scale * rng.standard_normal(n),
            10 * scale * rng.standard_normal(n))
