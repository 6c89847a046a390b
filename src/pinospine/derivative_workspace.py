"""The per-model constants and Pinocchio work data of the exact derivatives (issue 17).

:func:`pinospine.stride_gradients` and the derivative modules it calls
(:mod:`pinospine.transition_derivatives`, :mod:`pinospine.geometry_derivatives`,
:mod:`pinospine.phase_derivatives`) need, at every gradient evaluation, the same few things
that depend on the model alone: a Pinocchio ``Data`` of the flight model and of each stance
tree, the flight model *without gravity* (its recursive Newton–Euler derivatives at zero
velocity and acceleration ``a`` give ``M a``, ``d(M a)/dq`` and ``M`` in one call, with no
gravity term to subtract), and each phase's torque
matrix. :func:`workspace` builds them once per model and keeps them on the model's
:func:`pinospine.phases.engine`.

A workspace, like a model's own ``Data``, serves one thread at a time; the searches run in
processes, each with its own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .coordinates import FEET


@dataclass(frozen=True, eq=False)
class DerivativeWorkspace:
    """What the derivatives of one model reuse (see the module docstring).

    Attributes
    ----------
    data : pin.Data
        Work data of the flight model (never the model's own ``pin_data``, which the public API uses).
    free_model, free_data : pin.Model, pin.Data
        The flight model with gravity set to zero, and its data.
    stance_data : dict
        Foot -> work data of that foot's stance tree.
    torque_matrices : dict
        Phase kind -> the phase system's generalized force per N·m of each joint torque
        ``(n_sys, nj)``.
    lower : tuple of ndarray
        The strict lower triangle's indices of an ``(nv, nv)`` matrix.
    """

    data: pin.Data
    free_model: pin.Model
    free_data: pin.Data
    stance_data: dict
    torque_matrices: dict
    lower: tuple


def workspace(model) -> DerivativeWorkspace:
    """The :class:`DerivativeWorkspace` of a :class:`~pinospine.QuadrupedModel`, built on first
    use and kept on the model's :func:`~pinospine.phases.engine` (so it lives as long as that)."""
    from .phases import engine  # phases imports the model modules: import here, not at the top

    eng = engine(model)
    ws = getattr(eng, "derivative_workspace", None)
    if ws is None:
        ws = eng.derivative_workspace = _build(model, eng)
    return ws


def _build(model, eng) -> DerivativeWorkspace:
    mdl = model.pin_model
    free = pin.Model(mdl)
    free.gravity.setZero()
    torque = {}
    for kind in eng.systems:
        torque[kind] = np.column_stack([np.asarray(eng.system_torque(kind, {j: 1.0}), dtype=float)
                                        for j in model.joints])
        torque[kind].setflags(write=False)
    stance = {foot: eng.stance[foot].model.createData() for foot in FEET}
    return DerivativeWorkspace(mdl.createData(), free, free.createData(), stance, torque,
                               np.tril_indices(mdl.nv, -1))


def mass_matrix_products(ws: DerivativeWorkspace, qp: np.ndarray, a: np.ndarray, matrix: bool = True
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``(M a, d(M a)/dq, M)`` at Pinocchio configuration ``qp`` for a generalized
    acceleration (or velocity) ``a`` (Pinocchio coordinates): one
    ``computeRNEADerivatives`` of the gravity-free model at zero velocity, where the inverse
    dynamics is exactly ``M(q) a`` (the Coriolis term is quadratic in the velocity, so it and
    its derivative vanish there). Fresh arrays, symmetric ``M`` (None with ``matrix=False``)."""
    mdl, data = ws.free_model, ws.free_data
    dq, _dv, M = pin.computeRNEADerivatives(mdl, data, qp, np.zeros(mdl.nv), a)
    if matrix:
        M = np.array(M)
        M[ws.lower] = M.T[ws.lower]  # Pinocchio's C++ fills the upper triangle (pin 4.1's binding: both)
    else:
        M = None
    return data.tau.copy(), np.array(dq), M


__all__ = ["DerivativeWorkspace", "mass_matrix_products", "workspace"]
