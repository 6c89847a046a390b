"""The fast paths of the thesis-coordinate model API (:class:`pinospine.models.QuadrupedModel`).

One ``ndarray.dot`` per vector argument maps it to Pinocchio coordinates and checks it, into a
preallocated work buffer (:func:`_to_pin`); the constants and buffers the public methods use are
built once per model (:func:`init_fast_paths`); square impulse systems are solved by the LAPACK
gufunc behind ``np.linalg.solve`` without its wrapper (:func:`_solve`). docs/performance.md,
"The model API's own cost". A model, like its ``Data``, serves one thread at a time.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from . import _checks

_isfinite = math.isfinite

try:  # the gufunc behind np.linalg.solve, without its wrapper (~3 us of a 7x7 solve): same LAPACK call, same bits
    from numpy.linalg._umath_linalg import solve1 as _gufunc_solve1
except ImportError:  # pragma: no cover - numpy moved it
    _gufunc_solve1 = None


def _solve(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, list[float]]:
    """``x = np.linalg.solve(a, b)`` and ``x.tolist()``, for a square float ``a`` and a vector
    ``b``, minus the wrapper (the same gufunc, the same bits).

    A result that is not finite (an overflow: the impulse systems solved here have
    determinant +-1, or +-2 under the dissertation mapping, so they are never singular) and a
    warning raised as an error are left to ``np.linalg.solve`` itself, which decides as it
    always did."""
    if _gufunc_solve1 is not None:
        try:
            x = _gufunc_solve1(a, b, signature="dd->d")
        except RuntimeWarning:
            pass
        else:
            xs = x.tolist()
            if _isfinite(sum(xs)):  # Python floats: no overflow warning of their own
                return x, xs
    x = np.linalg.solve(a, b)
    return x, x.tolist()


def debug_lapack_solve():
    """For benchmarks only: the bare LAPACK gufunc :func:`_solve` calls (``solve1``, signature ``dd->d``), or None."""
    return _gufunc_solve1


def _to_pin(Pe: np.ndarray, value, out: np.ndarray, name: str, n: int) -> None:
    """Write ``P @ value`` (Pinocchio coordinates) to ``out[:n]``, checking ``value`` as
    :func:`pinospine._checks.vector` does (the same errors), at the cost of the map alone.

    ``Pe`` is ``P`` with a row of ones below it, so ``out[n]`` is the sum of the entries,
    finite exactly when every entry is (or on overflow, which the full check then accepts).
    ``ndarray.dot`` into ``out`` accepts exactly the length-``n`` inputs with a float64
    product (the same values ``np.asarray(value, dtype=float)`` gives); anything else
    (another shape, strings, objects, complex, ...) takes the full check, which raises as
    before. An infinite entry meets the zeros of ``P`` (``0 * inf``): numpy may warn
    "invalid value encountered in dot" before the error (with warnings as errors, that
    warning is caught here and the same error follows)."""
    try:
        Pe.dot(value, out)
    except Exception:
        ok = False
    else:
        ok = _isfinite(out[n])
    if not ok:  # outside the except clause: the error does not chain to the dot's
        Pe.dot(_checks.vector(name, value, n), out)  # raises for bad input (passes on a mere overflow of the sum)


def init_compiled_calls(model) -> None:
    """Set ``model._calls``: the compiled kernel's ``ModelCalls`` for ``model`` (its public
    calls made whole in C++, cpp/kernel/model_calls.hpp), or None when the compiled kernel is
    not built or not wanted (``PINOSPINE_KERNEL=python``): the public methods then take their
    Python paths, the reference the compiled ones are tested against. Called once per model,
    and again for a torque-mapping variant (its stance joint columns differ)."""
    model._calls = None
    from .kernel import _loader

    module = _loader.load()
    if module is None or not hasattr(module, "ModelCalls"):
        return
    from .kernel.spec import model_spec

    pm = model.pin_model
    try:
        spec = model_spec(pm, expand=False)  # joint for joint: the same joint indices as pm
    except ValueError:  # pragma: no cover - the model's checks admit revolute joints only
        return
    feet = np.array([[pm.frames[model.foot_frame[f]].parentJoint, *pm.frames[model.foot_frame[f]].placement.translation]
                     for f in ("rear", "front")], dtype=float)
    ankle = np.array([model.foot_joint[f] for f in ("rear", "front")], dtype=np.int64)
    model._calls = module.ModelCalls(spec, np.ascontiguousarray(model._P, dtype=float),
                                     np.ascontiguousarray(model._Pinv, dtype=float), feet, ankle,
                                     np.array(model._stance_joint_columns, dtype=float),
                                     np.array(model._joint_lstsq, dtype=float),
                                     np.array(model.cmap.joint_columns, dtype=float), list(model.joints))


def init_fast_paths(model) -> None:
    """Set ``model``'s constants and work buffers of the public calls' fast paths (once per model,
    by :class:`~pinospine.models.QuadrupedModel`)."""
    n, P = model.n, model._P
    model._Pe = np.ascontiguousarray(np.vstack([P, np.ones(n)]))  # P, then the sum row (see _to_pin)
    model._PT = np.ascontiguousarray(P.T)
    model._negP = np.ascontiguousarray(-P)
    model._tau0 = np.zeros(n)
    model._tau0.flags.writeable = False
    model._joint_slot = dict(model.cmap.joint_index)
    # three (n + 1,) buffers for mapped inputs and their (n,) views, handed to Pinocchio only
    # (never returned, never kept): one per vector argument of a call
    model._buf = tuple(np.empty(n + 1) for _ in range(3))
    model._bufn = tuple(b[:n] for b in model._buf)
    # the mid-flight least-squares joint impulses of a velocity jump: the joint columns are
    # constant, so lstsq(C, rhs) is L @ rhs with L = (C^T C)^-1 C^T (agrees to ~4e-15 relative)
    C = np.array(model.cmap.joint_columns, dtype=float)
    model._joint_lstsq = np.ascontiguousarray(np.linalg.solve(C.T @ C, C.T))
    # pin.crba's Python binding fills the whole symmetric matrix (Pinocchio's C++ crba only
    # the upper triangle): checked once, so mass_matrix symmetrises only if it ever does not
    M = pin.crba(model.pin_model, model.pin_model.createData(), np.linspace(0.3, 1.1, n))
    model._crba_full = bool(np.array_equal(M, M.T))
