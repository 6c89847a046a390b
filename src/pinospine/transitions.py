"""The stride's impulsive transitions: impulses, kinetic-energy change and the work of each
impulse for the five velocity jumps of a stride (CONVENTIONS §2).

At a stance transition the joint torque impulses, the stance foot's force impulse and its
ankle impulse produce the jump ``M(q) (qd+ - qd-)`` uniquely; at mid-flight only joint
impulses act (least squares; the momentum residual is reported). With the compiled kernel all
of a stride's jumps come from one call (``kernel.jumps``); :meth:`QuadrupedModel._jump` and
:func:`impulse_work` are the reference it is tested against.
"""

from __future__ import annotations

import weakref

import numpy as np

from .models import TransitionImpulses
from .phases import engine


def impulse_work(m, jump, qd_b, qd_a, foot) -> dict[str, float]:
    """Work of each impulse over the jump: impulse x mean of the before/after rates it acts on
    (exact for an impulse: velocities change linearly in time during it). Sums to the jump's
    kinetic-energy change."""
    imp: TransitionImpulses = jump.impulses
    rates = jump.columns.T @ (0.5 * (qd_b + qd_a))  # the rate each impulse acts on
    nj = len(m.joints)
    out = {j: float(imp.joints[j] * rates[i]) for i, j in enumerate(m.joints)}
    if foot is not None:
        out["foot_force"] = float(imp.force @ rates[nj:nj + 2])
        out["ankle"] = float(imp.ankle * rates[nj + 2])
    return out


def stride_jumps(m, rows: list) -> list[tuple]:
    """``(impulses, kinetic-energy change, work by impulse, foot velocity before, after)`` of
    each jump ``(q, qd_before, qd_after, foot)`` (thesis; foot None at mid-flight).

    All of a stride's jumps come from one kernel call (``kernel.jumps``: CRBA, joint
    Jacobians, kinetic energy, centroidal momentum, the square / least-squares solves; in C++
    or in the Python kernel). :meth:`QuadrupedModel._jump` and :func:`impulse_work` are the
    per-jump reference both are tested against (tests/test_compiled_kernel.py)."""
    kernel = engine(m).kernel
    const = _JUMP_CONSTANTS.get(m)
    if const is None:
        eng = engine(m)
        const = _JUMP_CONSTANTS[m] = (np.ascontiguousarray(m._P, dtype=float),
                                      np.ascontiguousarray(np.array(m.cmap.joint_columns), dtype=float),
                                      np.ascontiguousarray(np.array(m._stance_joint_columns), dtype=float),
                                      eng.sample_points["flight"], {"rear": 0, "front": 1, None: -1})
    P, JC, JC_stance, points, row_of = const
    if m.torque_mapping == "physical":
        X, H, Vf, E, W = _kernel_jumps(kernel, rows, P, JC, points, row_of)
    else:  # the stance transitions' joint columns differ from mid-flight's: one call per group
        groups = ([i for i, r in enumerate(rows) if r[3] is not None], [i for i, r in enumerate(rows) if r[3] is None])
        parts = [(idx, _kernel_jumps(kernel, [rows[i] for i in idx], P, cols, points, row_of))
                 for idx, cols in zip(groups, (JC_stance, JC), strict=True) if idx]
        X, H, Vf, E, W = (np.empty((len(rows),) + a.shape[1:]) for a in parts[0][1])
        for idx, res in parts:
            for out_arr, a in zip((X, H, Vf, E, W), res, strict=True):
                out_arr[idx] = a
    joints = m.joints
    nj = len(joints)
    out = []
    for i, (_, _, _, foot) in enumerate(rows):
        x, w = X[i].tolist(), W[i].tolist()
        if foot is None:
            imp = TransitionImpulses(dict(zip(joints, x[:nj], strict=True)), None, None, H[i].copy())
            work = dict(zip(joints, w[:nj], strict=True))
            vf_b = vf_a = None
        else:
            imp = TransitionImpulses(dict(zip(joints, x[:nj], strict=True)), X[i, nj:nj + 2].copy(), x[nj + 2],
                                     np.zeros(3))
            work = dict(zip(joints, w[:nj], strict=True))
            work["foot_force"] = w[nj] + w[nj + 1]
            work["ankle"] = w[nj + 2]
            vf_b, vf_a = Vf[i, :2].copy(), Vf[i, 2:].copy()
        out.append((imp, float(E[i, 1] - E[i, 0]), work, vf_b, vf_a))
    return out


def _kernel_jumps(kernel, rows, P, JC, points, row_of):
    Q = np.array([r[0] for r in rows])
    Vb = np.array([r[1] for r in rows])
    Va = np.array([r[2] for r in rows])
    return kernel.jumps("flight", Q, Vb, Va, [row_of[r[3]] for r in rows], P, JC, points)


_JUMP_CONSTANTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # per model: P, JC, foot points, rows



__all__ = ["impulse_work", "stride_jumps"]
