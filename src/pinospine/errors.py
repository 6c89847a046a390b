"""Exceptions raised by pinospine.

Every error a user can trigger with bad input is a :class:`PinospineError`, which derives
from :class:`ValueError`, and its message names the argument and what was expected.
"""

from __future__ import annotations


class PinospineError(ValueError):
    """Bad input to a pinospine function (the message names the argument)."""


class ModelError(PinospineError):
    """A model name, URDF file or URDF content that cannot be used."""


class ImpulseError(PinospineError):
    """A velocity jump that the allowed impulses cannot produce (e.g. a mid-flight jump that
    changes the linear or angular momentum)."""
