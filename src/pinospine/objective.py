"""The one objective wrapper every optimiser of the package calls (the search's two annealing
stages, the constructive seeder's stance and gait stages): an evaluation budget, a mask of the
free variables around a fixed vector (optionally scaled), the best value and point so far, and
an early stop — one implementation instead of one per optimiser.

An optimiser minimises ``objective(z)``; ``z`` are the free variables (scaled when ``scale``
is given: ``x[mask] = centre[mask] + z * scale``). When the budget is spent, or the stop test
says so, the call raises :class:`Stop`, which the optimiser's caller catches.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np


class Stop(Exception):
    """The objective's budget is spent or its stop test was met."""


class BudgetedObjective:
    """``value(x) -> (objective, result)`` wrapped for an optimiser.

    Parameters
    ----------
    value : callable
        ``x -> (objective value, anything to keep with it)`` on the full vector ``x``.
    budget : int
        Evaluations before :class:`Stop` is raised.
    fixed, mask : ndarray, optional
        The full vector's fixed values and which entries are free (default: every entry free,
        ``z`` is the full vector).
    scale : ndarray, optional
        With a mask: ``z`` is in units of ``scale`` around ``fixed[mask]``.
    stop : callable, optional
        ``(objective, result) -> bool``: stop (after recording) when true.
    """

    def __init__(self, value: Callable, budget: int, fixed: np.ndarray | None = None, mask: np.ndarray | None = None,
                 scale: np.ndarray | None = None, stop: Callable | None = None):
        self.value, self.budget = value, budget
        self.fixed, self.mask, self.scale, self.stop = fixed, mask, scale, stop
        self.count = 0
        self.best_f = math.inf
        self.best_x: np.ndarray | None = None
        self.best_result = None

    def full(self, z) -> np.ndarray:
        """The full vector of free variables ``z``."""
        z = np.asarray(z, dtype=float)
        if self.mask is None:
            return z
        x = self.fixed.copy()
        x[self.mask] = z if self.scale is None else self.fixed[self.mask] + z * self.scale
        return x

    def __call__(self, z) -> float:
        if self.count >= self.budget:
            raise Stop
        self.count += 1
        x = self.full(z)
        f, result = self.value(x)
        if f < self.best_f:
            self.best_f, self.best_x, self.best_result = f, x, result
            self.improved(f, x, result)
        if self.stop is not None and self.stop(f, result):
            raise Stop
        return f

    def improved(self, f: float, x: np.ndarray, result) -> None:
        """Called at every improvement (subclasses record history or report progress)."""


__all__ = ["BudgetedObjective", "Stop"]
