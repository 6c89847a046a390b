"""Local refinement of a gait: a constrained gradient method on the decision vector
(docs/search.md, "Local refinement").

Annealing ranks the strides it samples; it never walks down a slope. The refinement does:
scipy's SLSQP minimises the cost of transport subject to every feasibility check of the
stride (:data:`pinospine.constraints.CONSTRAINTS`, each check a separate inequality: its
:func:`~pinospine.constraints.margin`, in the constraint's natural scale, kept at least
:data:`MARGIN` inside its bound) within a box around the starting gait.

Gradients: forward differences of the whole evaluation, one evaluation per free variable, every
check's derivative from the same evaluations (the step :data:`STEP` times each variable's scale
:data:`SCALES`; the evaluation is smooth to about 1e-9 — the fixed points' tolerance, the
accuracy check and the closure's stopping test — so the derivatives are good to about 1e-4 of
their size). Where the functions are not smooth (a path check is the least value over a
phase's samples, so the sample that attains it can switch; the work sums absolute values)
SLSQP sees the active piece only, and a kink can stall it; it then stops with its best point
and the record says why. Strides that do not complete count as violating every check by 1
(scaled), which sends the line search back. Exact gradients (implicit differentiation of the
fixed points) would replace the differences without changing anything else here.

Deterministic: no random numbers; the same start and options give the same result (with a
private fixed-point table). The best feasible stride evaluated anywhere (line-search points and
difference points included) is the result, re-evaluated with dense trajectories (the search's
``samples_per_step=4``); it replaces the start only if it is feasible there and cheaper.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize

from . import _checks
from .constraints import margin
from .decision import decision_bounds, decision_names, decision_size, torque_limit
from .errors import PinospineError
from .fixed_point_table import FixedPointTable
from .formulation import formulation as make_formulation
from .gait import evaluate_gait
from .models import load_model
from .objective import Stop
from .records import GaitResult

# Every tunable of the refinement (docs/search.md, "Local refinement").
BOX = {"angle_range_deg": 10.0, "foot_range": 0.1, "timing_range": 0.2}  # the box around the start
SCALES = {"angle": 0.1, "foot_front": 0.05, "timing.T2": 0.01, "timing.T4": 0.01, "timing.v_extended": 0.5,
          "torque": 10.0}  # rad, m, s, s, m/s, N*m: one unit of the optimiser's variables
STEP = 1e-5  # forward-difference step, in units of SCALES
MARGIN = 1e-3  # every check kept this far inside its bound (its natural scale), for the dense re-check
INCOMPLETE_MARGIN = -1.0  # the margin of every check of a stride that does not complete
BUDGET = 1500  # evaluations (difference points included)
MAX_ITERATIONS = 60  # SLSQP iterations
FTOL = 1e-7  # SLSQP's stopping test on the cost of transport


@dataclass(frozen=True)
class Refinement:
    """Outcome of :func:`refine_gait`.

    Attributes
    ----------
    gait : GaitResult
        The refined gait (dense trajectories), or the start when nothing better was found.
    start : GaitResult
        The starting gait, evaluated the same way.
    improved : bool
        ``gait`` is feasible and cheaper than the start.
    evaluations, iterations : int
        Stride evaluations made (difference points included) and SLSQP iterations.
    status : str
        Why it stopped: SLSQP's message, ``"budget"``, or ``"no free variables"``.
    wall_time : float
        s.
    history : tuple of dict
        ``evaluation``, ``cost_of_transport`` of every new best feasible stride.
    """

    gait: GaitResult
    start: GaitResult
    improved: bool
    evaluations: int
    iterations: int
    status: str
    wall_time: float
    history: tuple = field(default=())


def variable_scales(model, n: int, timing: str) -> np.ndarray:
    """One unit of the optimiser's variables for each entry of a decision vector of ``n``
    values (with or without the two stance torques), from :data:`SCALES`."""
    names = list(decision_names(model, timing=timing))
    names += ["torque"] * (n - len(names))
    out = []
    for name in names:
        if name in SCALES:
            out.append(SCALES[name])
        elif name == "torque":
            out.append(SCALES["torque"])
        else:
            out.append(SCALES["angle"])
    return np.array(out[:n], dtype=float)


class _Problem:
    """The stride as SLSQP sees it: ``x -> (CoT, margins)`` memoised, forward-difference
    derivatives, the evaluation budget and the best feasible stride seen."""

    def __init__(self, m, speed, sf, x0, free, scale, form, table, samples_per_step, budget, t0):
        self.m, self.speed, self.sf, self.form, self.table = m, speed, sf, form, table
        self.x0, self.free, self.scale = x0, free, scale
        self.samples, self.budget, self.t0 = samples_per_step, budget, t0
        self.count = 0
        self.keys: list[tuple[str, str, str]] | None = None
        self.memo: dict[bytes, tuple[float, np.ndarray, GaitResult]] = {}
        self.best: GaitResult | None = None
        self.history: list[dict] = []
        self.last_f = math.nan

    def full(self, z: np.ndarray) -> np.ndarray:
        x = self.x0.copy()
        x[self.free] = self.x0[self.free] + np.asarray(z, dtype=float) * self.scale[self.free]
        return x

    def values(self, z: np.ndarray) -> tuple[float, np.ndarray]:
        x = self.full(z)
        key = x.tobytes()
        hit = self.memo.get(key)
        if hit is not None:
            return hit[0], hit[1]
        if self.count >= self.budget:
            raise Stop
        self.count += 1
        g = evaluate_gait(self.m, self.speed, self.sf, x, table=self.table, samples_per_step=self.samples,
                          formulation=self.form)
        by_key = {(c.name, c.where, c.side): margin(c) for c in g.constraint_values}
        if self.keys is None:
            self.keys = sorted(by_key)
        if g.complete:
            f = float(g.cost_of_transport)
            c = np.array([by_key.get(k, INCOMPLETE_MARGIN) for k in self.keys]) - MARGIN
            self.last_f = f
        else:  # the line search is sent back: every check counts as violated
            f = self.last_f if math.isfinite(self.last_f) else 1e3
            c = np.full(len(self.keys), INCOMPLETE_MARGIN - MARGIN)
        if g.feasible and (self.best is None or g.cost_of_transport < self.best.cost_of_transport):
            self.best = g
            self.history.append({"evaluation": self.count, "cost_of_transport": g.cost_of_transport,
                                 "wall_time": time.perf_counter() - self.t0})
        self.memo[key] = (f, c, g)
        return f, c

    def derivatives(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f0, c0 = self.values(z)
        n = len(z)
        df = np.zeros(n)
        dc = np.zeros((len(c0), n))
        for i in range(n):
            zi = np.array(z, dtype=float)
            zi[i] += STEP
            if zi[i] > self.zhi[i]:  # at the upper bound: the backward difference
                zi[i] = z[i] - STEP
                fi, ci = self.values(zi)
                df[i], dc[:, i] = (f0 - fi) / STEP, (c0 - ci) / STEP
                continue
            fi, ci = self.values(zi)
            if not self.memo[self.full(zi).tobytes()][2].complete and z[i] - STEP >= self.zlo[i]:  # step back
                zi[i] = z[i] - STEP
                fi, ci = self.values(zi)
                df[i], dc[:, i] = (f0 - fi) / STEP, (c0 - ci) / STEP
            else:
                df[i], dc[:, i] = (fi - f0) / STEP, (ci - c0) / STEP
        return df, dc


def refine_gait(model, speed: float, stride_frequency: float, x, *, formulation=None, budget: int = BUDGET,
                table: FixedPointTable | None = None, samples_per_step: int = 1,
                optimise_torques: bool = True) -> Refinement:
    """Refine a gait locally: minimise its cost of transport subject to every feasibility check.

    Parameters
    ----------
    model : QuadrupedModel or str
    speed, stride_frequency : float
        m/s and 1/s.
    x : array_like or GaitResult
        The starting decision vector (:func:`pinospine.decision_names` of the formulation's
        timing, with the two stance torques), or a gait.
    formulation : Formulation, dict or None
        The modelling choices (default: the package default).
    budget : int
        Stride evaluations at most (difference points included).
    table : FixedPointTable, optional
        Fixed-point warm starts (default: a private in-memory table, for reproducibility).
    samples_per_step : int
        Density of the trajectories the checks are made on during the refinement (the result
        is re-checked with 4).
    optimise_torques : bool
        Also vary the two stance torques (within +-60 N*m; a derived robot: its own bound).

    Returns
    -------
    Refinement
    """
    m = load_model(model)
    speed = _checks.positive("speed", speed)
    sf = _checks.positive("stride_frequency", stride_frequency)
    if isinstance(budget, bool) or not isinstance(budget, int | np.integer) or budget < 1:
        raise PinospineError(f"budget must be a positive integer number of evaluations, got {budget!r}")
    form = make_formulation(formulation)
    if isinstance(x, GaitResult):
        x = x.decision
    x0 = np.asarray(x, dtype=float).copy()
    base = decision_size(m, timing=form.timing)
    if x0.ndim != 1 or len(x0) != base + 2 or not np.all(np.isfinite(x0)):
        raise PinospineError(f"x must be a finite decision vector of {base + 2} values (the formulation's "
                             f"layout with the two stance torques), got shape {x0.shape}")
    table = table if table is not None else FixedPointTable(None)
    t0 = time.perf_counter()
    start = evaluate_gait(m, speed, sf, x0, table=table, samples_per_step=4, formulation=form)
    bounds = decision_bounds(m, x0, BOX["angle_range_deg"], foot_range=BOX["foot_range"],
                             stride_length=speed / sf, timing_range=BOX["timing_range"])
    if optimise_torques:
        bounds[base] = bounds[base + 1] = (-torque_limit(m), torque_limit(m))
    else:
        bounds[base] = (x0[base], x0[base])
        bounds[base + 1] = (x0[base + 1], x0[base + 1])
    scale = variable_scales(m, len(x0), form.timing)
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    free = hi > lo
    if m.kind == "rigid":
        free[0] = False  # the apex pitch is solved by the closure: the decision's is only a guess
    if not free.any():
        return Refinement(start, start, False, 0, 0, "no free variables", time.perf_counter() - t0)
    prob = _Problem(m, speed, sf, x0, free, scale, form, table, samples_per_step, int(budget), t0)
    prob.zlo, prob.zhi = (lo[free] - x0[free]) / scale[free], (hi[free] - x0[free]) / scale[free]
    zb = list(zip(prob.zlo, prob.zhi, strict=True))
    z0 = np.zeros(int(free.sum()))
    cache: dict = {}

    def grads(z):
        key = np.asarray(z, dtype=float).tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = prob.derivatives(np.asarray(z, dtype=float))
        return cache[key]

    iterations = [0]

    def count(_z):
        iterations[0] += 1

    status = "budget"
    try:
        res = minimize(lambda z: prob.values(z)[0], z0, jac=lambda z: grads(z)[0], method="SLSQP", bounds=zb,
                       constraints=[{"type": "ineq", "fun": lambda z: prob.values(z)[1],
                                     "jac": lambda z: grads(z)[1]}],
                       options={"maxiter": MAX_ITERATIONS, "ftol": FTOL}, callback=count)
        status = str(res.message)
        iterations[0] = int(getattr(res, "nit", iterations[0]))
    except Stop:
        pass
    gait, improved = start, False
    if prob.best is not None and (not start.feasible or prob.best.cost_of_transport < start.cost_of_transport):
        dense = evaluate_gait(m, speed, sf, prob.best.decision, table=table, samples_per_step=4, formulation=form)
        if dense.feasible and (not start.feasible or dense.cost_of_transport < start.cost_of_transport):
            gait, improved = dense, True
    return Refinement(gait, start, improved, prob.count, iterations[0], status, time.perf_counter() - t0,
                      tuple(prob.history))


__all__ = ["BOX", "BUDGET", "MARGIN", "Refinement", "refine_gait", "variable_scales"]
