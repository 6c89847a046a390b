"""Small argument checks shared by the public functions (messages name the argument)."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from .errors import PinospineError

_add_reduce = np.add.reduce


def vector(name: str, value, n: int) -> np.ndarray:
    """Return ``value`` as a finite float vector of length ``n`` or raise naming ``name``."""
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (n,) \
            and math.isfinite(_add_reduce(value)):  # the common case, fast (a finite sum: every entry finite)
        return value
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PinospineError(f"{name} must be a sequence of {n} numbers, got {value!r}") from exc
    if arr.shape != (n,):
        raise PinospineError(f"{name} must have shape ({n},), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise PinospineError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def positive(name: str, value, allow_zero: bool = False) -> float:
    """Return ``value`` as a finite positive float or raise naming ``name``."""
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise PinospineError(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        raise PinospineError(f"{name} must be a finite {'non-negative' if allow_zero else 'positive'} "
                             f"number, got {value!r}")
    return x


def choice(name: str, value, options) -> str:
    """Return ``value`` if it is one of ``options`` or raise naming ``name``."""
    if value not in options:
        raise PinospineError(f"{name} must be one of {', '.join(map(repr, options))}; got {value!r}")
    return value


def torques(name: str, value: Mapping[str, float] | None, joints) -> dict[str, float]:
    """Validate a ``{joint: N*m}`` mapping against the model's joint names."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise PinospineError(f"{name} must be a mapping {{joint: value}}, got {type(value).__name__}")
    out = {}
    for joint, g in value.items():
        if joint not in joints:
            raise PinospineError(f"{name}: unknown joint {joint!r}; expected one of {', '.join(joints)}")
        try:
            gf = float(g)
        except (TypeError, ValueError) as exc:
            raise PinospineError(f"{name}[{joint!r}] must be a number, got {g!r}") from exc
        if not math.isfinite(gf):
            raise PinospineError(f"{name}[{joint!r}] must be finite, got {g!r}")
        out[joint] = gf
    return out
