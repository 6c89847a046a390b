"""Stance phases as their own Pinocchio trees, rooted at the pinned foot.

With the stance foot pinned to the ground, the quadruped is a fixed-base open chain whose
root is a revolute "ankle" joint at the foot point: lower leg, knee, upper leg, hip, torso
(and spine, other torso half), other leg. Pinocchio models exactly that tree when it is
built by re-rooting the flight model — same bodies, same inertias, same joint points — so a
stance phase is plain ABA on n - 2 independent coordinates: no constraint, no drift (the
base position follows from the foot by forward kinematics) and its analytic derivatives are
the ordinary ``computeABADerivatives``. The dissertation wrote its stance equations the same
way, from the planted foot (Appendix B). ``stance_acceleration`` of the flight model
(Pinocchio's KKT contact dynamics) is the independent check of this construction
(``tests/test_stance_models.py``).

Coordinates: every revolute axis is +y (as in the flight model), so a tree joint traversed
from the old child to the old parent carries minus the old joint angle; the ankle carries the
absolute (Pinocchio-sense) pitch of the stance lower leg. All are constant linear
combinations of the thesis angles: ``q_tree = S @ q_thesis[2:]``, ``v_tree = S @ qd_thesis[2:]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from .coordinates import FEET

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_XZ = [0, 2]


@dataclass(eq=False)
class StanceModel:
    """The fixed-base tree of one stance (``foot`` pinned), with its coordinate map.

    Attributes
    ----------
    foot : str
        ``"rear"`` or ``"front"``.
    model, data : pinocchio.Model, pinocchio.Data
        The tree (joint 1 is the ankle at the foot point, which is the world origin) and its
        workspace.
    S, S_inv : (n-2, n-2) arrays
        ``q_tree = S @ q_thesis[2:]``.
    frames : dict
        Frame ids of ``base`` (the thesis (x, z) point), ``foot_rear``, ``foot_front``,
        ``hip_*``, ``knee_*`` (``spine``) in the tree.
    """

    foot: str
    model: pin.Model
    data: pin.Data
    S: np.ndarray
    S_inv: np.ndarray
    frames: dict[str, int] = field(default_factory=dict)

    @property
    def nv(self) -> int:
        return self.model.nv

    def to_tree(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Thesis ``(q, qd)`` (n,) to tree ``(q, v)`` (n-2,) (drops the base, which the pinned
        foot determines)."""
        return self.S @ q[2:], self.S @ qd[2:]

    def angles(self, q_tree: np.ndarray) -> np.ndarray:
        """Thesis angles (n-2,) of a tree configuration."""
        return self.S_inv @ q_tree

    def to_thesis(self, q_tree: np.ndarray, v_tree: np.ndarray, ground: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
        """Full thesis ``(q, qd)`` of a tree state with the foot at world point ``ground``."""
        m, d = self.model, self.data
        fid = self.frames["base"]
        pin.forwardKinematics(m, d, q_tree, v_tree)
        base = pin.updateFramePlacement(m, d, fid).translation[_XZ] + ground
        vbase = pin.getFrameVelocity(m, d, fid, _LWA).linear[_XZ]
        return (np.concatenate([base, self.S_inv @ q_tree]), np.concatenate([vbase, self.S_inv @ v_tree]))

    def base_offset(self, q_tree: np.ndarray) -> np.ndarray:
        """(x, z) of the base point relative to the stance foot."""
        m, d = self.model, self.data
        pin.forwardKinematics(m, d, q_tree)
        return pin.updateFramePlacement(m, d, self.frames["base"]).translation[_XZ].copy()

    def point(self, q_tree: np.ndarray, name: str) -> np.ndarray:
        """(x, z) of a named point relative to the stance foot."""
        m, d = self.model, self.data
        pin.forwardKinematics(m, d, q_tree)
        return pin.updateFramePlacement(m, d, self.frames[name]).translation[_XZ].copy()

    def ground_force(self, q_tree: np.ndarray, v_tree: np.ndarray, a_tree: np.ndarray) -> np.ndarray:
        """Force ``[Fx, Fz]`` (N, world) the ground exerts on the stance foot, from Pinocchio's
        RNEA: the spatial force transmitted through the ankle joint."""
        m, d = self.model, self.data
        pin.rnea(m, d, q_tree, v_tree, a_tree)
        f = d.f[1].linear.copy()  # in the ankle joint's frame
        # pin.rnea leaves data.oMi as it found it: the joint's placement comes from forward
        # kinematics (which leaves data.f alone), as the kernels' samples do
        pin.forwardKinematics(m, d, q_tree)
        return (d.oMi[1].rotation @ f)[_XZ]

    def torque(self, thesis_torque: np.ndarray) -> np.ndarray:
        """Tree generalized forces of a thesis generalized-force vector (n,) of joint torques
        (virtual work: ``tau_tree = S^-T tau_thesis[2:]``; joint torques have no x, z part)."""
        return self.S_inv.T @ thesis_torque[2:]


def build_stance_model(qm, foot: str) -> StanceModel:
    """Re-root the flight model ``qm`` (a :class:`~pinospine.models.QuadrupedModel`) at ``foot``.

    Joints are added depth-first (a joint's subtree right after it), as Pinocchio's CRBA
    requires.
    """
    if foot not in FEET:
        raise ValueError(f"foot must be 'rear' or 'front', got {foot!r}")
    m = qm.pin_model
    d = m.createData()
    pin.framesForwardKinematics(m, d, pin.neutral(m))
    r = qm.root_joint  # carries the torso; the joints above it are the massless planar root
    for jid in range(r, m.njoints):
        if not np.allclose(d.oMi[jid].rotation, np.eye(3), atol=1e-12):
            raise ValueError("re-rooting needs every joint frame world-aligned at the zero configuration")
    k = qm.foot_joint[foot]
    origin = d.oMf[qm.foot_frame[foot]].translation.copy()  # the foot point becomes the origin
    parents = list(m.parents)
    children = {i: [c for c in range(1, m.njoints) if parents[c] == i] for i in range(m.njoints)}
    idx_v = {j: m.joints[j].idx_v for j in range(r, m.njoints)}
    n_ang = m.nv - 2
    tree = pin.Model()
    tree.name = f"{qm.name}_{foot}_stance"
    tree.gravity = m.gravity
    rows: list[np.ndarray] = []
    tree_joint_of_body: dict[int, int] = {}
    body_origin: dict[int, np.ndarray] = {}

    def angle_row(entries: dict[int, float]) -> np.ndarray:
        r = np.zeros(n_ang)  # over Pinocchio angle slots v[2:]
        for v, c in entries.items():
            r[v - 2] += c
        return r

    # ankle row: absolute Pinocchio pitch of body k = root pitch + joints on the path to k
    path = {}
    j = k
    while j >= r:
        path[idx_v[j]] = path.get(idx_v[j], 0.0) + 1.0
        j = parents[j]

    def visit(body: int, parent_tree_joint: int, parent_origin: np.ndarray, joint_point: np.ndarray,
              name: str, row: np.ndarray) -> None:
        rel = joint_point - origin
        placement = pin.SE3(np.eye(3), rel - parent_origin)
        jid = tree.addJoint(parent_tree_joint, pin.JointModelRY(), placement, name)
        rows.append(row)
        inertia = m.inertias[body]
        lever = d.oMi[body].translation + inertia.lever - origin - rel
        tree.appendBodyToJoint(jid, pin.Inertia(inertia.mass, lever, inertia.inertia), pin.SE3.Identity())
        tree_joint_of_body[body] = jid
        body_origin[body] = rel
        for c in children[body]:  # old children: traversed forward
            if c not in tree_joint_of_body:
                visit(c, jid, rel, d.oMi[c].translation.copy(), m.names[c], angle_row({idx_v[c]: 1.0}))
        p = parents[body]
        if body > r and p not in tree_joint_of_body:  # old parent: traversed in reverse
            visit(p, jid, rel, d.oMi[body].translation.copy(), f"{m.names[body]}_reversed",
                  angle_row({idx_v[body]: -1.0}))

    visit(k, 0, np.zeros(3), origin.copy(), f"ankle_{foot}", angle_row(path))
    if len(tree_joint_of_body) != m.njoints - r:
        raise ValueError("re-rooting did not reach every body")

    def add_point(name: str, body: int, world_point: np.ndarray) -> None:
        jid = tree_joint_of_body[body]
        placement = pin.SE3(np.eye(3), world_point - origin - body_origin[body])
        frames[name] = tree.addFrame(pin.Frame(name, jid, 0, placement, pin.FrameType.OP_FRAME))

    frames: dict[str, int] = {}
    add_point("base", r, d.oMi[r].translation)
    for j in range(r + 1, m.njoints):
        add_point(m.names[j], parents[j], d.oMi[j].translation)
    for f in FEET:
        fr = m.frames[qm.foot_frame[f]]
        add_point(f"foot_{f}", fr.parentJoint, d.oMf[qm.foot_frame[f]].translation)
    L = np.array(rows)
    S = L @ qm.cmap.P[2:, 2:]
    S_inv = np.round(np.linalg.inv(S))  # integer unimodular
    if not np.allclose(S_inv @ S, np.eye(n_ang), atol=1e-12):
        raise ValueError("stance coordinate map is not unimodular")
    S.setflags(write=False)
    S_inv.setflags(write=False)
    return StanceModel(foot, tree, tree.createData(), S, S_inv, frames)
