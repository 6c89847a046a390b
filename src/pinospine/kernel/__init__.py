"""Phase kernels behind one interface (:class:`~pinospine.kernel.base.Kernel`): the Python
reference (:mod:`pinospine.kernel.python`) and the compiled one (:mod:`pinospine.kernel.compiled`,
C++ over the ``pin`` wheel's libpinocchio, built when a compiler is present). Which one runs is
read in one place, :func:`~pinospine.kernel.base.kernel_choice` (``PINOSPINE_KERNEL``)."""

from __future__ import annotations

from ..errors import PinospineError
from .base import FixedPointDirections, Flow, Kernel, Shot, Tableau, kernel_choice, reason, tableau
from .python import PythonKernel, nearest_rows_numpy


def make_kernel(systems, method, choice: str | None = None) -> Kernel:
    """The compiled kernel when built and wanted (``choice``: ``auto`` / ``compiled`` /
    ``python``; None: :func:`kernel_choice`), else the Python one."""
    choice = kernel_choice() if choice is None else choice
    if choice not in ("auto", "compiled", "python"):
        raise PinospineError(f"kernel must be 'auto', 'compiled' or 'python'; got {choice!r}")
    if choice != "python":
        try:
            from .compiled import CompiledKernel
        except ImportError as exc:
            if choice == "compiled":
                raise PinospineError(f"kernel='compiled' requested but the compiled kernel is unavailable: {exc}"
                                     ) from exc
        else:
            return CompiledKernel(systems, method)
    return PythonKernel(systems, method)


_RANKERS: dict = {}


def default_nearest_rows():
    """The table lookup's ranking for callers without a kernel at hand: the compiled one when
    built and wanted (:func:`kernel_choice`), else numpy's."""
    choice = kernel_choice()
    rank = _RANKERS.get(choice)
    if rank is None:
        rank = nearest_rows_numpy
        if choice != "python":
            try:
                from .compiled import nearest_rows as rank
            except ImportError:
                rank = nearest_rows_numpy
        _RANKERS[choice] = rank
    return rank


__all__ = ["FixedPointDirections", "Flow", "Kernel", "PythonKernel", "Shot", "Tableau", "default_nearest_rows",
           "kernel_choice", "make_kernel", "nearest_rows_numpy", "reason", "tableau"]
