"""Coverage of a sweep's grid: which point to search next, from which seeds, with how much
effort (docs/search.md, "Coverage").

The dissertation found most of its gaits from a neighbour's solution (§3.2.3). A sweep does
the same in both directions along speed and stride frequency:

- **Order.** The next point is the one nearest (in grid steps) to a point already solved
  feasibly, ties broken by the distance to the model's reference point; a grid with no
  feasible point yet starts from the reference point.
- **Seeds.** Each search starts from the built-in and shipped seeds plus the stored gaits of
  every finished neighbour within :data:`NEIGHBOUR_RADIUS` grid steps (feasible ones first,
  nearest first, at most :data:`MAX_NEIGHBOUR_SEEDS`); with ``constructive="fallback"`` a
  stance-first constructive seed is added to the attempts of a point that has no feasible
  neighbour.
- **Effort.** A point is searched with the first budget of its ladder, and again with the
  next budget and the next annealer seed (``rng + attempt``) while it stays infeasible, up to
  the last rung (an escalating per-point budget with restarts).
- **Retry.** A point that ended infeasible is searched once more (at most ``max_retries``
  times) when a neighbour of it is solved feasibly afterwards, seeded from that neighbour.

Every point's row records its attempts (budget, rng, seed origin, evaluations, outcome), the
number of restarts and the point its winning seed came from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from . import _checks
from .errors import PinospineError

# grid distance unit: 0.5 m/s of speed and 0.3 /s of stride frequency are one step (the paper
# grid's spacing)
SPEED_STEP = 0.5
FREQUENCY_STEP = 0.3
NEIGHBOUR_RADIUS = 1.5  # grid steps: the 8 surrounding points of a regular grid (scaled to a coarser grid)


def neighbour_radius(points) -> float:
    """:data:`NEIGHBOUR_RADIUS` scaled to the spacing of the grid ``points`` ((speed, stride
    frequency) pairs): on a grid twice as coarse as the paper's (every other speed and stride
    frequency) a point's 8 surrounding points are twice as far in grid steps."""
    def step(values, unit):
        v = sorted(set(round(x, 9) for x in values))
        gaps = [b - a for a, b in zip(v, v[1:], strict=False) if b - a > 1e-9]
        return min(gaps) / unit if gaps else 1.0

    pts = list(points)
    if not pts:
        return NEIGHBOUR_RADIUS
    scale = round(max(1.0, step([p[0] for p in pts], SPEED_STEP), step([p[1] for p in pts], FREQUENCY_STEP)), 9)
    return NEIGHBOUR_RADIUS * scale
MAX_NEIGHBOUR_SEEDS = 3
CONSTRUCTIVE = ("never", "fallback", "always")


def grid_distance(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Distance between two (speed, stride frequency) points in grid steps."""
    return math.hypot((a[0] - b[0]) / SPEED_STEP, (a[1] - b[1]) / FREQUENCY_STEP)


@dataclass(frozen=True)
class PointPolicy:
    """How much effort one sweep point gets.

    Attributes
    ----------
    budgets : tuple
        The escalating ladder: one search per rung (``"quick"``, ``"standard"``, ``"paper"``
        or an evaluation count) while the point stays infeasible.
    rng : int
        Annealer seed of the first attempt; attempt ``i`` uses ``rng + i``.
    constructive : {"never", "fallback", "always"}
        Add a stance-first constructive seed: never, on the last rung of a point with no
        feasible neighbour seed, or on every attempt.
    max_retries : int
        Re-searches of an infeasible point when a neighbour of it becomes feasible.
    refine : bool or int
        End every search with the local refinement (``search_gait(refine=...)``, the default);
        the point's budget label then carries ``+refine``.
    """

    budgets: tuple = ("quick",)
    rng: int = 0
    constructive: str = "never"
    max_retries: int = 1
    refine: bool | int = True

    def __post_init__(self):
        from .search import budget_split

        if not self.budgets:
            raise PinospineError("budgets must name at least one budget")
        for b in self.budgets:
            budget_split(b)
        if isinstance(self.rng, bool) or not isinstance(self.rng, int) or self.rng < 0:
            raise PinospineError(f"rng must be a non-negative integer, got {self.rng!r}")
        _checks.choice("constructive", self.constructive, CONSTRUCTIVE)
        if isinstance(self.max_retries, bool) or not isinstance(self.max_retries, int) or self.max_retries < 0:
            raise PinospineError(f"max_retries must be a non-negative integer, got {self.max_retries!r}")
        if not isinstance(self.refine, bool | int) or (not isinstance(self.refine, bool) and self.refine < 1):
            raise PinospineError(f"refine must be True, False or a positive number of evaluations, got {self.refine!r}")


@dataclass
class Frontier:
    """The sweep's state for one (model, formulation): finished points and their outcome,
    points in progress, retries made. Pure bookkeeping (no I/O), tested on its own."""

    reference: tuple[float, float]
    pending: list[tuple[float, float]]
    done: dict[tuple[float, float], bool] = field(default_factory=dict)  # point -> feasible
    running: set = field(default_factory=set)
    retries: dict[tuple[float, float], int] = field(default_factory=dict)
    grid: set | None = None  # the sweep's points (retries stay on it); None: any
    radius: float = NEIGHBOUR_RADIUS  # grid steps within which points are neighbours

    def feasible_points(self) -> list[tuple[float, float]]:
        return [p for p, ok in self.done.items() if ok]

    def priority(self, p: tuple[float, float]) -> tuple[float, float]:
        """Sort key of a pending point: distance to the nearest feasible finished point (inf
        when there is none), then to the reference point."""
        feas = self.feasible_points()
        near = min((grid_distance(p, q) for q in feas), default=math.inf)
        # rounded: 0.3 / 0.3 steps are not exactly 1 in floating point, and ties must be ties
        return (round(near, 9), round(grid_distance(p, self.reference), 9))

    def take(self) -> tuple[float, float] | None:
        """Remove and return the pending point to search next (None when none is pending)."""
        if not self.pending:
            return None
        p = min(self.pending, key=self.priority)
        self.pending.remove(p)
        self.running.add(p)
        return p

    def finish(self, p: tuple[float, float], feasible: bool, max_retries: int,
               seeded_from=()) -> list[tuple[float, float]]:
        """Record point ``p``'s outcome; returns the points queued again: when ``p`` is
        feasible, its infeasible finished neighbours on the grid; when it is not, ``p`` itself
        if a neighbour became feasible while it ran (one not in ``seeded_from``: every feasible
        neighbour there was when it was submitted). Each point at most ``max_retries`` times."""
        self.running.discard(p)
        self.done[p] = bool(feasible) or self.done.get(p, False)
        if not feasible:
            late = [q for q in self.feasible_points()
                    if q not in set(seeded_from) and 0 < grid_distance(p, q) <= self.radius]
            if late and self.retries.get(p, 0) < max_retries:
                self.retries[p] = self.retries.get(p, 0) + 1
                self.pending.append(p)
                return [p]
            return []
        again = []
        for q, ok in list(self.done.items()):
            if ok or q in self.running or q in self.pending or grid_distance(p, q) > self.radius:
                continue
            if self.grid is not None and q not in self.grid:  # a stored point the sweep was not asked for
                continue
            if self.retries.get(q, 0) < max_retries:
                self.retries[q] = self.retries.get(q, 0) + 1
                self.pending.append(q)
                again.append(q)
        return again


def neighbour_seeds(rows: dict[tuple[float, float], dict], p: tuple[float, float],
                    radius: float = NEIGHBOUR_RADIUS) -> list[tuple[str, list]]:
    """Seeds for point ``p`` from the stored final rows of its neighbours (``{(speed, sf): row}``
    with ``feasible`` and the gait's ``decision``): feasible ones first, nearest first, at most
    :data:`MAX_NEIGHBOUR_SEEDS`; an infeasible complete neighbour only when no feasible one is
    near. Each seed is ``("neighbour@SPEED,SF", decision)`` (:func:`neighbours_of` gives the
    points themselves)."""
    near = [(grid_distance(p, q), q, r) for q, r in rows.items() if 0 < grid_distance(p, q) <= radius]
    feas = sorted((d, q, r) for d, q, r in near if r["feasible"])
    chosen = feas[:MAX_NEIGHBOUR_SEEDS]
    if not chosen:
        rest = sorted((d, q, r) for d, q, r in near if r.get("complete"))
        chosen = rest[:1]
    return [(f"neighbour@{q[0]:g},{q[1]:g}", r["decision"]) for _, q, r in chosen]


def neighbours_of(rows: dict[tuple[float, float], dict], p: tuple[float, float],
                  radius: float = NEIGHBOUR_RADIUS) -> list[tuple[float, float]]:
    """The points :func:`neighbour_seeds` takes its seeds from, in the same order."""
    near = [(grid_distance(p, q), q, r) for q, r in rows.items() if 0 < grid_distance(p, q) <= radius]
    feas = sorted((d, q) for d, q, r in near if r["feasible"])[:MAX_NEIGHBOUR_SEEDS]
    if feas:
        return [q for _, q in feas]
    rest = sorted((d, q) for d, q, r in near if r.get("complete"))[:1]
    return [q for _, q in rest]


def feasible_neighbours(rows: dict[tuple[float, float], dict], p: tuple[float, float],
                        radius: float = NEIGHBOUR_RADIUS) -> set:
    """Every feasible stored point within ``radius`` grid steps of ``p``."""
    return {q for q, r in rows.items() if r["feasible"] and 0 < grid_distance(p, q) <= radius}


__all__ = ["CONSTRUCTIVE", "Frontier", "NEIGHBOUR_RADIUS", "PointPolicy", "feasible_neighbours", "grid_distance",
           "neighbour_radius", "neighbour_seeds", "neighbours_of"]
