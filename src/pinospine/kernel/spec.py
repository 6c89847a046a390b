"""Export a pinocchio Model as a plain dict the compiled kernel rebuilds in C++.

A Boost.Python ``pin.Model`` cannot be handed to the nanobind extension, so the model crosses the
boundary as data: :func:`model_spec` writes, for every joint ``i >= 1`` in index order (Pinocchio's
depth-first order), its name, parent index, joint type, ``jointPlacement`` and the body inertia
attached to it, plus gravity and armature. The C++ side (``pinospine._kernel.System``) calls
``addJoint`` + ``appendBodyToJoint`` in the same order and reproduces the model exactly.

The dict holds only str / int / float / lists (JSON-serialisable, picklable, hashable via
:func:`spec_digest`).

Composite joints are expanded by default (:func:`expand_composites`): in pin 4.1.0
``computeABADerivatives`` and ``computeRNEADerivatives`` return wrong partial derivatives for a
``JointModelComposite`` (PX, PZ, RY) root -- errors of order 1-10 in ddq/dq and ddq/dv against
finite differences of ``aba`` -- while the same model with the sub-joints as separate joints
(massless intermediate bodies) has the same ``aba`` (to 1e-15) and correct derivatives. The
expanded model has the same q, v and tau vectors (same order), so nothing else changes.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

import numpy as np
import pinocchio as pin

SPEC_FORMAT = 1

_SIMPLE = {
    "JointModelPX": "PX",
    "JointModelPY": "PY",
    "JointModelPZ": "PZ",
    "JointModelRX": "RX",
    "JointModelRY": "RY",
    "JointModelRZ": "RZ",
}
_UNALIGNED = {
    "JointModelRevoluteUnaligned": "RevoluteUnaligned",
    "JointModelPrismaticUnaligned": "PrismaticUnaligned",
}


def _floats(a: Any) -> list:
    return np.asarray(a, dtype=float).tolist()


def _placement(M: pin.SE3) -> dict:
    return {"rotation": _floats(M.rotation), "translation": _floats(M.translation)}


def _simple_joint(jm: Any, where: str) -> dict:
    short = jm.shortname()
    if short in _SIMPLE:
        return {"type": _SIMPLE[short]}
    if short in _UNALIGNED:
        return {"type": _UNALIGNED[short], "axis": _floats(jm.extract().axis)}
    raise ValueError(
        f"{where}: joint type {short} is not supported by the compiled kernel "
        "(supported: 1-DoF prismatic/revolute, and composites of them)"
    )


_NV_VECTORS = ("armature", "damping", "friction", "rotorInertia", "rotorGearRatio",
               "effortLimit", "velocityLimit", "lowerEffortLimit", "upperEffortLimit",
               "lowerVelocityLimit", "upperVelocityLimit", "lowerDryFrictionLimit",
               "upperDryFrictionLimit")
_NQ_VECTORS = ("lowerPositionLimit", "upperPositionLimit", "positionLimitMargin",
               "referenceConfigurations")


def expand_composites(model: pin.Model) -> pin.Model:
    """Copy of ``model`` where every composite joint is replaced by the chain of its sub-joints.

    The first sub-joint gets the composite's placement times its own, the last one the
    composite's name and body inertia (the intermediate ones: ``"<name>:<k>"``, zero inertia),
    and the composite's children hang from the last one. q / v / tau keep their order, so the
    per-DoF vectors (armature, limits, ...) are copied as they are. Frames are not copied.
    Returns ``model`` itself when it has no composite joint.
    """
    if all(model.joints[i].shortname() != "JointModelComposite" for i in range(1, model.njoints)):
        return model
    out = pin.Model()
    out.name = model.name
    new_id = {0: 0}
    for i in range(1, model.njoints):
        jm = model.joints[i]
        parent = new_id[model.parents[i]]
        if jm.shortname() == "JointModelComposite":
            jc = jm.extract()
            for k in range(jc.njoints):
                sub = jc.joints[k].extract()
                if sub.shortname() == "JointModelComposite":
                    raise ValueError(f"joint {model.names[i]}: nested composite joints")
                place = (model.jointPlacements[i] * jc.jointPlacements[k] if k == 0
                         else jc.jointPlacements[k])
                last = k == jc.njoints - 1
                parent = out.addJoint(parent, sub, place,
                                      model.names[i] if last else f"{model.names[i]}:{k}")
        else:
            parent = out.addJoint(parent, jm, model.jointPlacements[i], model.names[i])
        out.appendBodyToJoint(parent, model.inertias[i], pin.SE3.Identity())
        out.inertias[parent] = model.inertias[i]  # exact copy (no rounding of the lever)
        new_id[i] = parent
    assert out.nq == model.nq and out.nv == model.nv
    for name in _NV_VECTORS + _NQ_VECTORS:
        if hasattr(model, name):
            value = getattr(model, name)
            try:
                setattr(out, name, value.copy() if isinstance(value, np.ndarray) else value)
            except (TypeError, AttributeError, ValueError):
                pass
    out.gravity = pin.Motion(model.gravity.vector.copy())
    return out


def model_spec(model: pin.Model, expand: bool = True) -> dict:
    """Return the kernel spec of an unconstrained model whose joints are all Euclidean 1-DoF
    (PX/PY/PZ/RX/RY/RZ, revolute/prismatic unaligned) or composites of those, so nq == nv.

    ``expand=True`` (default) exports :func:`expand_composites` (model), whose analytical
    derivatives are right; ``expand=False`` exports composite joints as such (type
    ``"Composite"`` with their sub-joints), reproducing the model joint for joint.
    """
    if expand:
        model = expand_composites(model)
    if model.nq != model.nv:
        raise ValueError(f"model {model.name!r}: nq ({model.nq}) != nv ({model.nv}); "
                         "the kernel integrates q and v in R^n")
    if len(model.mimicking_joints) > 0:
        raise ValueError(f"model {model.name!r}: mimic joints are not supported")
    joints = []
    for i in range(1, model.njoints):
        jm = model.joints[i]
        where = f"joint {i} ({model.names[i]})"
        if jm.shortname() == "JointModelComposite":
            jc = jm.extract()
            subs = []
            for k in range(jc.njoints):
                sub = jc.joints[k].extract()
                if sub.shortname() == "JointModelComposite":
                    raise ValueError(f"{where}: nested composite joints are not supported")
                d = _simple_joint(sub, f"{where} sub-joint {k}")
                d["placement"] = _placement(jc.jointPlacements[k])
                subs.append(d)
            jd: dict = {"type": "Composite", "subjoints": subs}
        else:
            jd = _simple_joint(jm, where)
        Y = model.inertias[i]
        joints.append({
            "name": model.names[i],
            "parent": int(model.parents[i]),
            **jd,
            "placement": _placement(model.jointPlacements[i]),
            "inertia": {
                "mass": float(Y.mass),
                "lever": _floats(Y.lever),
                "inertia": _floats(Y.inertia),
            },
        })
    return {
        "format": SPEC_FORMAT,
        "name": model.name,
        "nq": int(model.nq),
        "nv": int(model.nv),
        "gravity": _floats(np.concatenate([model.gravity.linear, model.gravity.angular])),
        "armature": _floats(model.armature),
        "joints": joints,
    }


def spec_digest(spec: dict) -> str:
    """Stable hash of a spec (e.g. a cache key for compiled Systems in worker processes)."""
    return hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()[:16]
