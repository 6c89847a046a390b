"""Locate the optional compiled kernel ``pinospine._kernel``.

``load()`` returns the extension module, or ``None`` (with one warning per process) when it was
not built, cannot be loaded, or was built against another pinocchio than the one imported now.
Set ``PINOSPINE_KERNEL=python`` to force the pure-Python kernel.
"""

from __future__ import annotations

import warnings
from types import ModuleType

from .base import kernel_choice

_state: dict = {}


def load() -> ModuleType | None:
    if "module" in _state:
        return _state["module"]
    module, reason = None, None
    if kernel_choice() == "python":
        reason = "PINOSPINE_KERNEL=python"
    else:
        try:
            # Loads libpinocchio_default.so of the pin wheel first, so the extension resolves it
            # even where its rpath ($ORIGIN/../cmeel.prefix/lib) does not point at the wheel.
            import pinocchio

            from .. import _kernel as module  # type: ignore[attr-defined]
        except ImportError as exc:  # not built, or a shared library is missing
            module, reason = None, f"{type(exc).__name__}: {exc}"
        else:
            if module.PINOCCHIO_VERSION != pinocchio.__version__:
                reason = (f"built against pinocchio {module.PINOCCHIO_VERSION}, "
                          f"running {pinocchio.__version__}; reinstall pinospine")
                module = None
    if module is None and reason != "PINOSPINE_KERNEL=python":
        warnings.warn(f"pinospine: compiled kernel unavailable ({reason}); using the "
                      "pure-Python kernel", RuntimeWarning, stacklevel=2)
    _state["module"], _state["reason"] = module, reason
    return module


def reason() -> str | None:
    """Why the compiled kernel is not used (None when it is)."""
    load()
    return _state["reason"]
