"""The torque mapping variants of a model (:mod:`pinospine.formulation`'s ``torque_mapping``).

:func:`with_torque_mapping` makes (once, cached) the variant of a
:class:`~pinospine.models.QuadrupedModel` whose joint torques and stance-transition joint
impulses act as Appendix B's non-physical ``DgsT`` says; :func:`model_for` is the variant a
``Formulation`` evaluates on.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import _checks

if TYPE_CHECKING:
    from .models import QuadrupedModel


def with_torque_mapping(model: QuadrupedModel, torque_mapping: str) -> QuadrupedModel:
    """``model`` whose joint torques and stance-transition joint impulses map as
    ``torque_mapping`` says (:mod:`pinospine.formulation`).

    ``"physical"``: a joint torque acts between the two bodies it joins (CONVENTIONS §2).
    ``"dissertation"`` (**not physical**): as Appendix B's ``DgsT``, the haunch torque
    ``hip_rear`` also puts ``-G`` on the rear torso angle (theta, or theta1) and the shoulder
    torque ``hip_front`` ``-G`` on the front one (theta, or theta2) — an external moment on
    the torso that no ground contact supplies. It applies to the stance torques
    (:meth:`QuadrupedModel.torque_vector`, hence the stance phases) and to the joint impulse
    columns of the four stance transitions; the mid-flight transition keeps the physical
    columns (there the foot is off the ground and the closure's exact momentum balance is what
    makes the stride cyclic; with DgsT's columns the mid-flight jump would have no exact
    solution). Variants are cached; the variant's :attr:`physical_model` is the model itself.
    """
    mapping = _checks.choice("torque_mapping", torque_mapping, ("physical", "dissertation"))
    base = model.physical_model
    if mapping == "physical":
        return base
    variant = _VARIANTS.get((id(base), mapping))
    if variant is not None and variant.physical_model is base:
        return variant
    import copy

    from .model_fast_paths import init_compiled_calls

    variant = copy.copy(base)
    variant.pin_data = base.pin_model.createData()
    variant.torque_mapping = mapping
    variant.physical_model = base
    cols = np.array(base.cmap.joint_columns, dtype=float)
    torso = {"hip_rear": "theta" if base.kind == "rigid" else "theta1",
             "hip_front": "theta" if base.kind == "rigid" else "theta2"}
    extra = {}
    for joint, coord in torso.items():
        e = np.zeros(base.n)
        e[base.coordinates.index(coord)] = -1.0
        extra[joint] = e
        cols[:, base.joints.index(joint)] += e
    cols.flags.writeable = False
    variant._stance_joint_columns = cols
    variant._columns_t = variant._columns_template()
    variant._buf = tuple(np.empty(base.n + 1) for _ in range(3))
    variant._bufn = tuple(b[:base.n] for b in variant._buf)
    variant._torso_extra = extra
    init_compiled_calls(variant)  # its own compiled calls: the stance joint columns differ
    _VARIANTS[(id(base), mapping)] = variant
    return variant


def model_for(model: QuadrupedModel, formulation) -> QuadrupedModel:
    """The variant of ``model`` a :class:`~pinospine.formulation.Formulation` evaluates on."""
    return with_torque_mapping(model, formulation.torque_mapping)


_VARIANTS: dict[tuple[int, str], QuadrupedModel] = {}
