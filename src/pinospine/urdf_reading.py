"""Reading a pinospine URDF into a planar Pinocchio model: where the shipped URDFs are, the
planar root ``(x, z, pitch)`` added at load time, and the checks that the model is the planar
chain of physical bodies the API promises (:class:`pinospine.models.QuadrupedModel` builds on
what this returns).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from . import _checks
from .errors import ModelError

BUILTIN_MODELS = ("rigid", "articulated")  # the URDFs shipped with the package


def urdf_path(name: str) -> Path:
    """Path of a built-in model's URDF (``"rigid"`` or ``"articulated"``).

    Looks inside the installed package first (``pinospine/urdf``), then in the source
    tree's top-level ``urdf/`` (editable installs and a plain checkout).
    """
    _checks.choice("name", name, BUILTIN_MODELS)
    try:
        res = resources.files("pinospine") / "urdf" / f"{name}.urdf"
        if res.is_file():
            return Path(str(res))
    except (ModuleNotFoundError, FileNotFoundError):  # pragma: no cover - defensive
        pass
    here = Path(__file__).resolve().parent
    for cand in (here / "urdf" / f"{name}.urdf", here.parent.parent / "urdf" / f"{name}.urdf"):
        if cand.is_file():
            return cand
    raise ModelError(f"the URDF of built-in model {name!r} is missing from the installation")


ROOT_JOINTS = ("root_x", "root_z", "root_pitch")


def _with_planar_root(xml: str, source: str) -> str:
    """Return URDF text with the planar root (forward, vertical, pitch) added above its root link.

    The root is three 1-DoF joints (prismatic x, prismatic z, revolute about +y) with two
    massless links between them, rather than one ``JointModelComposite(PX, PZ, RY)``: Pinocchio
    4.1's ``computeABADerivatives`` returns wrong ``ddq_dq``/``ddq_dv`` for that composite root
    (off by O(g) at rest against central differences of ``aba``; the canary
    ``tests/test_kernel_spec.py::test_pin_composite_derivative_bug_is_still_there`` fails once
    a Pinocchio release fixes it), and the separate joints cost under 10 % more per ABA call.
    Coordinates stay Euclidean (nq == nv).
    """
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise ModelError(f"model: malformed URDF in {source}: {exc}") from exc
    if root.tag != "robot":
        raise ModelError(f"model: malformed URDF in {source}: the root element is <{root.tag}>, not <robot>")
    links = [el.get("name") for el in root.findall("link")]
    children = {el.find("child").get("link") for el in root.findall("joint") if el.find("child") is not None}
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise ModelError(f"model: URDF in {source} must have exactly one root link, found {roots}")
    chain = [("planar_root_x", "prismatic", "1 0 0"), ("planar_root_z", "prismatic", "0 0 1")]
    parent = "planar_root_world"
    ET.SubElement(root, "link", name=parent)
    for (link, kind, axis), jname in zip(chain + [(roots[0], "revolute", "0 1 0")], ROOT_JOINTS, strict=True):
        if link != roots[0]:
            ET.SubElement(root, "link", name=link)
        joint = ET.SubElement(root, "joint", name=jname, type=kind)
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=link)
        ET.SubElement(joint, "origin", xyz="0 0 0", rpy="0 0 0")
        ET.SubElement(joint, "axis", xyz=axis)
        ET.SubElement(joint, "limit", lower="-1e6", upper="1e6", effort="1e6", velocity="1e6")
        parent = link
    return ET.tostring(root, encoding="unicode")


_PLANE_TOL = 1e-9  # m, and the same for direction cosines: "in the sagittal plane"


def check_planar(pm: pin.Model, source: str) -> None:
    """Refuse a model that is not the planar chain the API promises, with the reason: every
    body below the planar root needs a finite positive mass, a finite symmetric
    positive-definite inertia and its centre of mass in the sagittal (x-z) plane; every joint
    turns about the y axis and sits in that plane; the feet lie in it."""
    for j in range(len(ROOT_JOINTS) + 1, pm.njoints):
        name = pm.names[j]
        joint = pm.joints[j]
        axis = None
        if joint.shortname() == "JointModelRY":
            axis = np.array([0.0, 1.0, 0.0])
        elif joint.shortname() == "JointModelRevoluteUnaligned":
            axis = np.asarray(joint.extract().axis, dtype=float)
        if axis is None or abs(abs(axis[1]) - 1.0) > _PLANE_TOL:
            raise ModelError(f"model: joint {name!r} in {source} must turn about the y axis (the sagittal plane's "
                             f"normal); it is a {joint.shortname()}{'' if axis is None else f' with axis {axis}'}")
        placement = pm.jointPlacements[j]
        R, t = placement.rotation, placement.translation
        if not (np.all(np.isfinite(t)) and abs(t[1]) <= _PLANE_TOL
                and abs(R[1, 1] - 1.0) <= _PLANE_TOL and max(abs(R[0, 1]), abs(R[1, 0]), abs(R[1, 2]), abs(R[2, 1]))
                <= _PLANE_TOL):
            raise ModelError(f"model: joint {name!r} in {source} must sit in the x-z plane and turn only about y; "
                             f"its origin is xyz {t.tolist()} with rotation {R.round(6).tolist()}")
    for j in range(len(ROOT_JOINTS), pm.njoints):
        name, inertia = pm.names[j], pm.inertias[j]
        mass, lever, rot = inertia.mass, np.asarray(inertia.lever), np.asarray(inertia.inertia)
        if not (math.isfinite(mass) and mass > 0.0):
            raise ModelError(f"model: the body on joint {name!r} in {source} has mass {mass!r}; expected a finite "
                             "positive mass (kg)")
        if not (np.all(np.isfinite(lever)) and abs(lever[1]) <= _PLANE_TOL):
            raise ModelError(f"model: the body on joint {name!r} in {source} has its centre of mass at "
                             f"{lever.tolist()} (joint frame); expected a finite point with y = 0")
        if not np.all(np.isfinite(rot)) or np.max(np.abs(rot - rot.T)) > 1e-12 * max(1.0, np.max(np.abs(rot))) \
                or np.linalg.eigvalsh(0.5 * (rot + rot.T)).min() <= 0.0:
            raise ModelError(f"model: the body on joint {name!r} in {source} has inertia {rot.round(9).tolist()} "
                             "(kg*m^2 about its centre of mass); expected a finite symmetric positive-definite matrix")
    for f in pm.frames:
        if f.name in ("foot_rear", "foot_front"):
            t = pm.frames[pm.getFrameId(f.name)].placement.translation
            if not (np.all(np.isfinite(t)) and abs(t[1]) <= _PLANE_TOL):
                raise ModelError(f"model: frame {f.name!r} in {source} must lie in the x-z plane; it is at "
                                 f"{t.tolist()}")


def read_urdf(xml: str, source: str, gravity: float) -> tuple[pin.Model, object]:
    """``(model, visual model or None)`` of URDF text with the planar root added and gravity
    ``gravity`` (m/s^2) along -z; malformed XML raises :class:`ModelError`."""
    xml = _with_planar_root(xml, source)
    try:
        pm = pin.buildModelFromXML(xml)
    except Exception as exc:  # Pinocchio raises RuntimeError/ValueError on malformed XML
        raise ModelError(f"model: malformed URDF in {source}: {exc}") from exc
    pm.gravity = pin.Motion(np.array([0.0, 0.0, -gravity]), np.zeros(3))
    visual = None
    try:
        visual = pin.buildGeomFromUrdfString(pm, xml, pin.GeometryType.VISUAL)
    except Exception:  # visuals are optional (meshes may be missing)
        visual = None
    return pm, visual


__all__ = ["BUILTIN_MODELS", "ROOT_JOINTS", "check_planar", "read_urdf", "urdf_path"]
