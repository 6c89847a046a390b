"""Planar virtual-leg models of real quadrupeds, derived from the URDFs example-robot-data ships
(docs/robots.md).

The dissertation's model is a sagittal "virtual-leg" quadruped: the fore pair and the hind
pair of legs each act as one leg. :func:`derivation` builds that model from a robot's URDF in
its nominal pose (every joint angle zero): each pair's thighs become one upper segment and
their shanks (with the feet) one lower segment — masses summed, the centre of mass at the
mass-weighted mean of the pair's (x-z), the pitch inertia ``I_yy`` the sum of theirs about
that point (parallel axis); the thigh and shank lengths are the x-z distances hip (flexion)
joint -> knee joint -> foot frame; the hip-to-hip length is the distance between the fore and
hind hip flexion joints; everything else (the base and the hip abduction links) is the torso.
With ``spine=True`` the torso is split at the hips' midpoint into two halves joined by the
spine joint. The model is written with the project's link, joint and frame names
(docs/models.md), so :func:`pinospine.load_model` and everything after it take it unchanged.

What is conserved, exactly: the total mass, and the whole-body pitch inertia about the centre
of mass in the nominal pose (the derived model in the nominal pose has every body's x-z centre
of mass where the source's lumped bodies have it). Not conserved: the lateral (y) offsets,
which do not enter ``I_yy`` and have no place in a planar model; the roll and yaw inertias;
the abduction joints (held at zero, their links part of the torso); a foot's radius (the foot
is the foot frame's point). ``derive_model`` writes the URDF; a derived model's name
(``"solo12"``, ``"solo12_spine"``, ...: :func:`model_names`) is also a model name
:func:`pinospine.load_model` resolves, so stored gaits re-load by name.

Speeds and stride frequencies of a derived model scale by Froude number from the
dissertation's 24 kg model (:func:`froude_scale`): ``v ∝ sqrt(g L)``, ``SF ∝ sqrt(g / L)``
with ``L`` the leg length ``l1 + l2`` (0.6 m in the dissertation).
"""

from __future__ import annotations

import hashlib
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import ModelError

#: robot name -> (its URDF under example-robot-data's ``robots/`` folder, what it is)
ROBOTS: dict[str, tuple[str, str]] = {
    "solo8": ("solo_description/robots/solo.urdf", "ODRI Solo-8 (no abduction joints)"),
    "solo12": ("solo_description/robots/solo12.urdf", "ODRI Solo-12"),
    "a1": ("a1_description/urdf/a1.urdf", "Unitree A1"),
    "go1": ("go1_description/urdf/go1.urdf", "Unitree Go1"),
    "go2": ("go2_description/urdf/go2.urdf", "Unitree Go2"),
    "laikago": ("laikago_description/urdf/laikago.urdf", "Unitree Laikago"),
    "anymal_b": ("anymal_b_simple_description/robots/anymal.urdf", "ANYbotics ANYmal B"),
    "anymal_c": ("anymal_c_simple_description/urdf/anymal.urdf", "ANYbotics ANYmal C"),
    "b1": ("b1_description/urdf/b1.urdf", "Unitree B1"),
    "hyq": ("hyq_description/robots/hyq_no_sensors.urdf", "IIT HyQ"),
}
SPINE_SUFFIX = "_spine"  # "solo12_spine": the spine-jointed model of solo12
REFERENCE_LEG_LENGTH = 0.6  # m, l1 + l2 of the dissertation's model (Table 3.1)
REFERENCE_MASS = 24.0  # kg, the dissertation's model
_AXIS_TOL = 1e-6  # |axis . y| >= 1 - tol: a joint that turns about the pitch axis
_FOOT = re.compile(r"foot$", re.IGNORECASE)


# ----------------------------------------------------------------------------- the data
def data_root() -> tuple[Path, str]:
    """``(robots folder, version)`` of the installed example-robot-data, located through the
    distribution's own file list (the file ending in ``share/example-robot-data/package.xml``)."""
    import importlib.metadata as md

    try:
        dist = md.distribution("example-robot-data")
    except md.PackageNotFoundError as exc:
        raise ModelError("robot: example-robot-data is not installed (pip install example-robot-data); the "
                         "derived models are built from its URDFs") from exc
    for f in dist.files or ():
        if str(f).replace("\\", "/").endswith("share/example-robot-data/package.xml"):
            return Path(dist.locate_file(f)).parent / "robots", dist.version
    raise ModelError(f"robot: example-robot-data {dist.version} ships no share/example-robot-data/package.xml; "
                     "cannot locate its robots")


def available() -> dict[str, Path | None]:
    """``{robot: its URDF, or None when the installed example-robot-data lacks it}``."""
    try:
        root, _ = data_root()
    except ModelError:
        return {name: None for name in ROBOTS}
    return {name: (root / rel if (root / rel).is_file() else None) for name, (rel, _) in ROBOTS.items()}


def source_urdf(robot: str) -> Path:
    """The URDF of ``robot`` in the installed example-robot-data (:class:`ModelError` naming the
    robot when it is unknown or the installed wheel does not ship it)."""
    if robot not in ROBOTS:
        raise ModelError(f"robot must be one of {', '.join(ROBOTS)}; got {robot!r}")
    root, version = data_root()
    path = root / ROBOTS[robot][0]
    if not path.is_file():
        raise ModelError(f"robot {robot!r}: the installed example-robot-data {version} does not ship it "
                         f"(no robots/{ROBOTS[robot][0]})")
    return path


def model_names() -> tuple[str, ...]:
    """Every derived model's name: ``robot`` (rigid back) and ``robot_spine`` (spine joint)."""
    return tuple(n for r in ROBOTS for n in (r, r + SPINE_SUFFIX))


def parse_name(name) -> tuple[str, bool] | None:
    """``(robot, spine)`` of a derived model's name, else None."""
    if not isinstance(name, str):
        return None
    if name in ROBOTS:
        return name, False
    if name.endswith(SPINE_SUFFIX) and name[:-len(SPINE_SUFFIX)] in ROBOTS:
        return name[:-len(SPINE_SUFFIX)], True
    return None


def model_name(robot: str, spine: bool = False) -> str:
    return robot + (SPINE_SUFFIX if spine else "")


# ----------------------------------------------------------------------------- lumping
@dataclass(frozen=True)
class Body:
    """A planar rigid body: mass (kg), centre of mass ``(x, z)`` (m; world frame of the nominal
    pose, or a derived link's frame) and pitch inertia about it (kg*m^2)."""

    mass: float
    com: tuple[float, float]
    inertia: float


def lump(bodies) -> Body:
    """One body for several rigidly held together: masses summed, the centre of mass their
    mass-weighted mean, the pitch inertia the sum of theirs about it (parallel axis)."""
    bodies = [b for b in bodies if b.mass > 0.0]
    m = math.fsum(b.mass for b in bodies)
    if not m > 0.0:
        raise ModelError("robot: a lumped segment has no mass")
    cx = math.fsum(b.mass * b.com[0] for b in bodies) / m
    cz = math.fsum(b.mass * b.com[1] for b in bodies) / m
    inertia = math.fsum(b.inertia + b.mass * ((b.com[0] - cx) ** 2 + (b.com[1] - cz) ** 2) for b in bodies)
    return Body(m, (cx, cz), inertia)


def _rotate(p, phi: float) -> tuple[float, float]:
    """``p = (x, z)`` turned counter-clockwise by ``phi`` in the x-right / z-up drawing."""
    c, s = math.cos(phi), math.sin(phi)
    return (c * p[0] - s * p[1], s * p[0] + c * p[1])


def _local(body: Body, origin, phi: float) -> Body:
    """``body`` in the frame at ``origin`` turned by ``phi`` (the link frame of a segment)."""
    return Body(body.mass, _rotate((body.com[0] - origin[0], body.com[1] - origin[1]), -phi), body.inertia)


def _direction(v) -> float:
    """The thesis angle ``phi`` of a segment along ``v``: ``v / |v| = (sin phi, -cos phi)``."""
    return math.atan2(v[0], -v[1])


@dataclass(frozen=True)
class Leg:
    """One virtual leg: its hip, knee and foot points (nominal pose, world x-z), segment lengths
    (m), the lumped upper and lower segments in their link frames, and the source bodies'
    joint names."""

    hip: tuple[float, float]
    knee: tuple[float, float]
    foot: tuple[float, float]
    upper_length: float
    lower_length: float
    upper: Body
    lower: Body
    joints: tuple[str, ...]


@dataclass(frozen=True)
class Derivation:
    """A derived planar model: what :func:`urdf_text` writes and the docs table reports.

    ``torso`` holds ``{"torso": Body}`` (rigid) or ``{"rear_torso", "front_torso"}`` (spine),
    each in its link frame (origin at the hips' midpoint, which is the spine joint); ``nominal``
    is the source's nominal pose in thesis coordinates (CONVENTIONS §1); ``pitch`` the
    whole-body pitch inertia about the centre of mass in that pose (kg*m^2, from the source's
    bodies); ``torso_tilt`` the hip line's pitch in that pose (rad; 0 for every shipped robot);
    ``source`` the URDF's path under ``robots/`` and ``digest`` its SHA-256."""

    robot: str
    name: str
    spine: bool
    source: str
    version: str
    digest: str
    total_mass: float
    half_length: float
    legs: dict[str, Leg]
    torso: dict[str, Body]
    nominal: tuple[float, ...]
    pitch: float
    torso_tilt: float

    @property
    def leg_length(self) -> float:
        """Mean of the two virtual legs' ``l1 + l2`` (m): the Froude length."""
        return 0.5 * sum(leg.upper_length + leg.lower_length for leg in self.legs.values())

    @property
    def froude_scale(self) -> float:
        return math.sqrt(self.leg_length / REFERENCE_LEG_LENGTH)


def _world_bodies(pm, data) -> list[Body]:
    """Each joint's body (fixed children merged by the URDF parser) in the world frame."""
    out = []
    for j in range(pm.njoints):
        y = data.oMi[j].act(pm.inertias[j])
        out.append(Body(float(y.mass), (float(y.lever[0]), float(y.lever[2])), float(y.inertia[1, 1])))
    return out


def _subtree(pm, j: int) -> set[int]:
    out = {j}
    for k in range(j + 1, pm.njoints):  # depth-first order: a subtree follows its root
        if pm.parents[k] in out:
            out.add(k)
    return out


def derivation(robot: str, spine: bool = False) -> Derivation:
    """The planar virtual-leg model of ``robot`` (a key of :data:`ROBOTS`); see the module's
    docstring and docs/robots.md for the rules."""
    import pinocchio as pin

    path = source_urdf(robot)
    _, version = data_root()
    text = path.read_bytes()
    try:
        pm = pin.buildModelFromXML(text.decode("utf-8"))
    except Exception as exc:  # Pinocchio raises RuntimeError/ValueError on a URDF it cannot read
        raise ModelError(f"robot {robot!r}: cannot read {path}: {exc}") from exc
    data = pm.createData()
    q0 = pin.neutral(pm)
    if pm.nq != pm.nv:
        raise ModelError(f"robot {robot!r}: expected 1-DoF revolute joints only (nq {pm.nq}, nv {pm.nv})")
    pin.forwardKinematics(pm, data, q0)
    pin.updateFramePlacements(pm, data)
    J = pin.computeJointJacobians(pm, data, q0)
    axis = {j: J[3:6, pm.joints[j].idx_v] for j in range(1, pm.njoints)}  # world axes, nominal pose

    def pitch_joint(j: int) -> bool:
        return j > 0 and pm.joints[j].shortname().startswith("JointModelR") and abs(abs(axis[j][1]) - 1) <= _AXIS_TOL

    def xz(p) -> tuple[float, float]:
        return (float(p[0]), float(p[2]))

    feet = {}
    for i, f in enumerate(pm.frames):
        if _FOOT.search(f.name) and f.type == pin.FrameType.BODY:
            feet.setdefault(f.parentJoint, xz(data.oMf[i].translation))
    if len(feet) != 4:
        raise ModelError(f"robot {robot!r}: expected 4 foot frames (a BODY frame named *foot), found {len(feet)}")
    legs = []
    for knee, foot in feet.items():
        hip = pm.parents[knee]
        while hip > 0 and not pitch_joint(hip):
            hip = pm.parents[hip]
        if not (pitch_joint(knee) and hip > 0):
            raise ModelError(f"robot {robot!r}: the leg of joint {pm.names[knee]!r} needs a hip and a knee turning "
                             "about the pitch (y) axis")
        legs.append((hip, knee, foot))
    legs.sort(key=lambda leg: data.oMi[leg[0]].translation[0])
    hind, fore = legs[:2], legs[2:]
    if not min(data.oMi[h].translation[0] for h, _, _ in fore) > max(data.oMi[h].translation[0] for h, _, _ in hind):
        raise ModelError(f"robot {robot!r}: cannot tell its fore legs from its hind legs by their hips' x")
    world = _world_bodies(pm, data)
    group = {}
    for side, pair in (("rear", hind), ("front", fore)):
        for hip, knee, _ in pair:
            lower = _subtree(pm, knee)
            for j in _subtree(pm, hip):
                group[j] = (side, "lower" if j in lower else "upper")
    torso_bodies = [j for j in range(pm.njoints) if j not in group]

    def mean(points):
        return (sum(p[0] for p in points) / len(points), sum(p[1] for p in points) / len(points))

    out_legs, raw = {}, {}
    for side, pair in (("rear", hind), ("front", fore)):
        hip = mean([xz(data.oMi[h].translation) for h, _, _ in pair])
        knee = mean([xz(data.oMi[k].translation) for _, k, _ in pair])
        foot = mean([f for _, _, f in pair])
        upper = lump(world[j] for j, g in group.items() if g == (side, "upper"))
        lower = lump(world[j] for j, g in group.items() if g == (side, "lower"))
        phi_u = _direction((knee[0] - hip[0], knee[1] - hip[1]))
        phi_l = _direction((foot[0] - knee[0], foot[1] - knee[1]))
        names = tuple(pm.names[j] for h, k, _ in pair for j in sorted(_subtree(pm, h)))
        out_legs[side] = Leg(hip, knee, foot, math.dist(hip, knee), math.dist(knee, foot),
                             _local(upper, hip, phi_u), _local(lower, knee, phi_l), names)
        raw[side] = (phi_u, phi_l, upper, lower)
    hr, hf = out_legs["rear"].hip, out_legs["front"].hip
    origin = mean([hr, hf])
    a = 0.5 * math.dist(hr, hf)
    beta = math.atan2(hf[1] - hr[1], hf[0] - hr[0])  # the hip line's pitch (0 for every shipped robot)
    torso = lump(world[j] for j in torso_bodies)
    if spine:
        halves = _split(robot, [world[j] for j in torso_bodies], origin, beta, a)
        torso_links = {k: _local(b, origin, beta) for k, b in halves.items()}
    else:
        torso_links = {"torso": _local(torso, origin, beta)}
    whole = lump(world)
    # thesis coordinates of the nominal pose: leg angles from the torso's downward perpendicular
    angles = (raw["rear"][1] - beta, raw["rear"][0] - beta, raw["front"][0] - beta, raw["front"][1] - beta)
    nominal = (origin[0], origin[1]) + ((beta, beta) if spine else (beta,)) + angles
    return Derivation(robot=robot, name=model_name(robot, spine), spine=spine, source=ROBOTS[robot][0],
                      version=version, digest=hashlib.sha256(text).hexdigest(), total_mass=whole.mass,
                      half_length=a, legs=out_legs, torso=torso_links, nominal=tuple(float(v) for v in nominal),
                      pitch=whole.inertia, torso_tilt=beta)


def _split(robot: str, bodies: list[Body], origin, beta: float, a: float) -> dict[str, Body]:
    """The torso's bodies as two halves meeting at ``origin`` (the hips' midpoint; world frame).

    A body whose centre of mass lies behind the midpoint (along the hip line) goes to the rear
    half, in front of it to the front half, on it half to each. The base (the first body, the
    URDF's root link) is one body across the split: it is shared as a uniform bar would be —
    each part's centre of mass at ``d = a/2`` from the spine joint (the centre of its half; nearer
    if the base's own inertia is too small to leave each part an eighth of it, as the
    dissertation's halves of a uniform torso have), masses chosen so that the base's centre of
    mass is kept, and the base's remaining pitch inertia shared in proportion to mass. Mass,
    centre of mass and pitch inertia of the torso are conserved exactly.
    """
    e = (math.cos(beta), math.sin(beta))
    n = (-e[1], e[0])
    base, rest = bodies[0], bodies[1:]
    parts = {"rear_torso": [], "front_torso": []}
    for b in rest:
        if b.mass <= 0.0:
            continue
        s = (b.com[0] - origin[0]) * e[0] + (b.com[1] - origin[1]) * e[1]
        if s < 0.0:
            parts["rear_torso"].append(b)
        elif s > 0.0:
            parts["front_torso"].append(b)
        else:
            half = Body(0.5 * b.mass, b.com, 0.5 * b.inertia)
            parts["rear_torso"].append(half)
            parts["front_torso"].append(half)
    if base.mass > 0.0:
        m, ic = base.mass, base.inertia
        dx, dz = base.com[0] - origin[0], base.com[1] - origin[1]
        sc, nc = dx * e[0] + dz * e[1], dx * n[0] + dz * n[1]
        d = min(0.5 * a, math.sqrt(0.75 * ic / m + sc * sc))
        if not abs(sc) < d:
            raise ModelError(f"robot {robot!r}: its base's centre of mass is {sc:+.3f} m from the hips' midpoint, "
                             "too far to split the torso there")
        residual = ic - m * (d * d - sc * sc)
        for key, sign in (("rear_torso", -1.0), ("front_torso", 1.0)):
            mk = m * (0.5 + sign * sc / (2.0 * d))
            com = (origin[0] + sign * d * e[0] + nc * n[0], origin[1] + sign * d * e[1] + nc * n[1])
            parts[key].append(Body(mk, com, residual * mk / m))
    return {k: lump(v) for k, v in parts.items()}


# ----------------------------------------------------------------------------- the URDF
_COLOURS = {
    "torso": "0.55 0.55 0.60 1", "rear_torso": "0.50 0.55 0.65 1", "front_torso": "0.65 0.55 0.50 1",
    "rear_upper_leg": "0.85 0.35 0.25 1", "rear_lower_leg": "0.95 0.65 0.20 1",
    "front_upper_leg": "0.20 0.45 0.85 1", "front_lower_leg": "0.25 0.75 0.55 1",
}
_LIMIT = '<limit lower="-6.2832" upper="6.2832" effort="1000" velocity="1000"/>'


def _f(v: float) -> str:
    return repr(float(v)) if v != 0 else "0"  # shortest text that reads back to the same double


def _link(name: str, body: Body, flat_axis: str, visual: str) -> str:
    small = 0.01 * body.inertia  # out-of-plane moment: irrelevant to planar motion, kept physical
    ixx, izz = (small, body.inertia) if flat_axis == "x" else (body.inertia, small)
    return (f'  <link name="{name}">\n    <inertial>\n      <origin xyz="{_f(body.com[0])} 0 {_f(body.com[1])}" '
            f'rpy="0 0 0"/>\n      <mass value="{_f(body.mass)}"/>\n      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" '
            f'iyy="{_f(body.inertia)}" iyz="0" izz="{_f(izz)}"/>\n    </inertial>\n{visual}  </link>\n')


def _r(v: float) -> str:
    return f"{round(float(v), 6):g}"  # a visual's size and place: readable, not exact


def _visual(name: str, x: float, z: float, geometry: str) -> str:
    return (f'    <visual>\n      <origin xyz="{_r(x)} 0 {_r(z)}" rpy="0 0 0"/>\n'
            f'      <geometry>{geometry}</geometry>\n'
            f'      <material name="{name}_colour"><color rgba="{_COLOURS[name]}"/></material>\n    </visual>\n')


def _joint(name: str, parent: str, child: str, x: float, z: float, revolute: bool = True) -> str:
    extra = f'\n    <axis xyz="0 1 0"/>\n    {_LIMIT}' if revolute else ""
    return (f'  <joint name="{name}" type="{"revolute" if revolute else "fixed"}">\n    <parent link="{parent}"/>\n'
            f'    <child link="{child}"/>\n    <origin xyz="{_f(x)} 0 {_f(z)}" rpy="0 0 0"/>{extra}\n  </joint>\n')


def urdf_text(d: Derivation) -> str:
    """The URDF of a derivation, with the project's link, joint and frame names (docs/models.md).
    Numbers are written so that they read back to the same doubles."""
    size = d.half_length / 0.3  # visuals scaled from the dissertation's model
    radius = 0.025 * d.leg_length / REFERENCE_LEG_LENGTH
    a = d.half_length
    box = f'<box size="{{}} {_r(0.12 * size)} {_r(0.08 * size)}"/>'
    if d.spine:
        body = "".join(_link(k, d.torso[k], "x", _visual(k, sign * a / 2, 0.0, box.format(_r(a))))
                       for k, sign in (("rear_torso", -1), ("front_torso", 1)))
        body += _joint("spine", "rear_torso", "front_torso", 0.0, 0.0)
        parents = {"rear": "rear_torso", "front": "front_torso"}
    else:
        body = _link("torso", d.torso["torso"], "x", _visual("torso", 0.0, 0.0, box.format(_r(2 * a))))
        parents = {"rear": "torso", "front": "torso"}
    for side, sign in (("rear", -1.0), ("front", 1.0)):
        leg = d.legs[side]
        for seg, b, length in (("upper", leg.upper, leg.upper_length), ("lower", leg.lower, leg.lower_length)):
            cyl = f'<cylinder radius="{_r(radius)}" length="{_r(length)}"/>'
            body += _link(f"{side}_{seg}_leg", b, "z", _visual(f"{side}_{seg}_leg", 0.0, -length / 2, cyl))
        body += f'  <link name="foot_{side}"/>\n'
        body += _joint(f"hip_{side}", parents[side], f"{side}_upper_leg", sign * a, 0.0)
        body += _joint(f"knee_{side}", f"{side}_upper_leg", f"{side}_lower_leg", 0.0, -leg.upper_length)
        body += _joint(f"foot_{side}_fixed", f"{side}_lower_leg", f"foot_{side}", 0.0, -leg.lower_length,
                       revolute=False)
    return (f'<?xml version="1.0"?>\n<!-- Derived by pinospine.robots (docs/robots.md) from example-robot-data '
            f'{d.version} robots/{d.source}\n     (sha256 {d.digest[:16]}): the {ROBOTS[d.robot][1]} as a planar '
            f'virtual-leg model, {"spine joint" if d.spine else "rigid back"}.\n     Sagittal plane x-z, revolute '
            f'axes +y; the planar root (x, z, pitch) is added at load time. -->\n'
            f'<robot name="pinospine_{d.name}">\n{body}</robot>\n')


# ----------------------------------------------------------------------------- models
def cache_dir() -> Path:
    """Where :func:`derive_model` writes by default: ``$XDG_CACHE_HOME/pinospine/robots`` (else
    ``~/.cache/pinospine/robots``)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "pinospine" / "robots"


def derived_urdf(name: str) -> tuple[str, str]:
    """``(URDF text, source description)`` of a derived model's name (:func:`model_names`)."""
    parsed = parse_name(name)
    if parsed is None:
        raise ModelError(f"model: {name!r} is not a derived robot model; expected one of {', '.join(model_names())}")
    d = derivation(*parsed)
    return urdf_text(d), f"example-robot-data {d.version}: robots/{d.source}"


def derive_model(robot: str, spine: bool = False, path: str | Path | None = None):
    """Derive the planar virtual-leg model of ``robot`` (docs/robots.md) and write its URDF.

    Parameters
    ----------
    robot : str
        A key of :data:`ROBOTS` (``pinospine models list``).
    spine : bool
        Split the torso at the hips' midpoint with a spine joint (the articulated model).
    path : path, optional
        Where to write the URDF (default: ``cache_dir() / "<name>.urdf"``); its folder is
        created. An unchanged file is not rewritten.

    Returns
    -------
    (QuadrupedModel, Path)
        The model (named ``robot`` or ``robot_spine``: the model :func:`pinospine.load_model`
        gives for that name; ``load_model(path)`` gives the same model named after the file)
        and the path written.
    """
    from .models import load_model

    if not isinstance(spine, bool):
        raise ModelError(f"spine must be True or False, got {spine!r}")
    d = derivation(robot, spine)
    text = urdf_text(d)
    target = Path(path) if path is not None else cache_dir() / f"{d.name}.urdf"
    if target.is_dir():
        raise ModelError(f"path: {str(target)!r} is a directory; expected a .urdf file path")
    try:
        if not (target.is_file() and target.read_text() == text):
            target.parent.mkdir(parents=True, exist_ok=True)
            tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
            tmp.write_text(text)
            os.replace(tmp, target)  # whole or not at all, for sweeps' workers reading it meanwhile
    except OSError as exc:
        raise ModelError(f"path: cannot write {str(target)!r}: {exc.strerror or exc}") from exc
    return load_model(d.name), target


def leg_length(model) -> float:
    """Mean of the two legs' ``l1 + l2`` (m) of a loaded model, from its joint placements."""
    pm = model.pin_model
    total = 0.0
    for foot in ("rear", "front"):
        total += float(np.linalg.norm(pm.jointPlacements[pm.getJointId(f"knee_{foot}")].translation))
        total += float(np.linalg.norm(pm.frames[pm.getFrameId(f"foot_{foot}")].placement.translation))
    return 0.5 * total


def derived_name(model) -> str | None:
    """The derived model a loaded model is (told by its URDF's robot name
    ``pinospine_<name>``, so a copy written elsewhere is one too), else None."""
    robot_name = getattr(getattr(model, "pin_model", None), "name", "")
    if robot_name.startswith("pinospine_") and parse_name(robot_name[len("pinospine_"):]) is not None:
        return robot_name[len("pinospine_"):]
    return None


def froude_scale(model) -> float:
    """``sqrt(L / 0.6 m)`` of a derived model (a model or a derived model's name; ``L`` its leg
    length): speeds scale by it and stride frequencies by its inverse (equal Froude number
    ``v^2 / (g L)`` and ``SF^2 L / g``). 1.0 for every other model."""
    if isinstance(model, str):
        if parse_name(model) is None:
            return 1.0
        from .models import load_model

        model = load_model(model)
    if derived_name(model) is None:
        return 1.0
    return math.sqrt(leg_length(model) / REFERENCE_LEG_LENGTH)


def torque_scale(model) -> float:
    """``(M L) / (24 kg * 0.6 m)`` of a derived model (torques at equal Froude number scale with
    ``M g L``); 1.0 for every other model."""
    if derived_name(model) is None:
        return 1.0
    return model.total_mass * leg_length(model) / (REFERENCE_MASS * REFERENCE_LEG_LENGTH)


def scaled(values, factor: float) -> tuple[float, ...]:
    """Grid values times ``factor``, rounded to 1e-3 (m/s, 1/s); unchanged for a factor of 1."""
    if factor == 1.0:
        return tuple(values)
    return tuple(round(float(v) * factor, 3) for v in values)


__all__ = ["ROBOTS", "Body", "Derivation", "Leg", "available", "cache_dir", "data_root", "derivation",
           "derive_model", "derived_name", "derived_urdf", "froude_scale", "leg_length", "lump", "model_names",
           "parse_name", "scaled", "source_urdf", "torque_scale", "urdf_text"]
