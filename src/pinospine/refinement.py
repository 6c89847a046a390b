"""Local refinement of a gait: a constrained gradient method on the decision vector
(docs/search.md, "Local refinement").

Annealing ranks the strides it samples; it never walks down a slope. The refinement does:
scipy's SLSQP minimises the cost of transport subject to every feasibility check of the
stride (:data:`pinospine.constraints.CONSTRAINTS`, each check a separate inequality: its
:func:`~pinospine.constraints.margin`, in the constraint's natural scale, kept at least
:data:`MARGIN` inside its bound) within a box around the starting gait.

Gradients (:data:`GRADIENTS`): by default the stride's exact gradients
(:func:`pinospine.stride_gradients.stride_gradients`, computed only where SLSQP asks for
derivatives: about one evaluation an iteration); or forward differences of the whole evaluation,
one evaluation per free variable, every check's derivative from the same evaluations (the step
:data:`STEP` times each variable's scale :data:`SCALES`; the evaluation is smooth to about 1e-9 —
the fixed points' tolerance, the accuracy check and the closure's stopping test — so the
derivatives are good to about 1e-4 of their size). A stride that does not complete has no
gradients: its derivatives are the differences. The cost sums absolute values (each joint impulse's work, or eq. 3.11's
kinetic-energy changes), which have a kink where a term crosses zero; by default the
refinement takes them in epigraph form (:data:`ABSOLUTE`, :func:`cost_terms`): one slack
variable per term, minimised, with ``slack >= term`` and ``slack >= -term`` as two smooth
inequalities, so a term crossing zero is no kink. What stays non-smooth (a path check is the
least value over a phase's samples, so the sample that attains it can switch; a stance
torque's work is the total variation of its angle over the samples) SLSQP sees piece by
piece, and a kink can stall it; it then stops with its best point and the record says why.
Strides that do not complete count as violating every check by 1 (scaled), which sends the
line search back.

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
from .models import GRAVITY, load_model
from .objective import Stop
from .records import GaitResult
from .torque_mapping import model_for

# Every tunable of the refinement (docs/search.md, "Local refinement").
BOX = {"angle_range_deg": 10.0, "foot_range": 0.1, "timing_range": 0.2}  # the box around the start
SCALES = {"angle": 0.1, "foot_front": 0.05, "timing.T2": 0.01, "timing.T4": 0.01, "timing.v_extended": 0.5,
          "torque": 10.0}  # rad, m, s, s, m/s, N*m: one unit of the optimiser's variables
STEP = 1e-5  # forward-difference step, in units of SCALES
MARGIN = 1e-3  # every check kept this far inside its bound (its natural scale), for the dense re-check
INCOMPLETE_MARGIN = -1.0  # the margin of every check of a stride that does not complete
BUDGET = 1500  # evaluations (difference points included)
MAX_ITERATIONS = 60  # SLSQP iterations (forward differences: each costs one evaluation per free variable)
MAX_ITERATIONS_EXACT = 500  # SLSQP iterations with exact gradients (about one evaluation each)
FTOL = 1e-7  # SLSQP's stopping test on the cost of transport
ABSOLUTE_FORMS = ("epigraph", "direct", "chained")
ABSOLUTE = "epigraph"  # how the cost's absolute values are treated (refine_gait's ``absolute``; docs/search.md)
GRADIENT_METHODS = ("exact", "differences")
GRADIENTS = "exact"  # refine_gait's ``gradients``: exact (stride_gradients) or forward differences (docs/search.md)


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


def cost_terms(m, g: GaitResult) -> tuple[float, np.ndarray]:
    """The cost of transport of a complete gait as ``smooth + sum(|terms|)`` (both in CoT units,
    J / (m g SL)): the refinement's epigraph form. ``actuator_work`` / ``joint_work``: the terms
    are every joint's signed impulse work at every transition (``absolute_power``: its impulse
    times the mean ``|rate|`` through it, ``energetics.impulse_powers``), the smooth part the stance
    torques' work, and (``actuator_work``, ``absolute_power``) each stance transition's ground work ``c`` charged
    when positive, ``max(c, 0) = c/2 + |c/2|``: ``c/2`` smooth and ``c/2`` a term;
    ``absolute_power_ankle``: ``absolute_power``'s joint terms, each ankle impulse times the mean
    ``|rate|`` through it (``energetics.ankle_power``) and the foot force's work in place of the
    ground's;
    ``kinetic_energy`` (eq. 3.11): the terms are the signed kinetic-energy changes of the five
    transitions and the two stances, nothing smooth."""
    from .energetics import ankle_power, contact_work, impulse_powers

    weight_sl = m.total_mass * GRAVITY * g.stride_length
    cost = g.formulation.cost
    if cost == "absolute_power_ankle":  # joints and ankle through their impulses, the foot force's push
        mm = model_for(m, g.formulation)
        terms = [float(v) for t in g.transitions.values() for v in impulse_powers(mm, t)]
        feet = [t for t in g.transitions.values() if t.foot is not None]
        terms += [ankle_power(mm, t) for t in feet]
        half = [0.5 * float(t.work_by_joint["foot_force"]) for t in feet]
        parts = g.metrics["actuator_work_parts"]
        smooth = sum(parts[lab] for lab in ("2", "4") if lab in parts) + sum(half)
        terms += half
    elif cost in ("actuator_work", "joint_work", "absolute_power"):
        if cost == "absolute_power":  # each joint impulse through it (energetics.absolute_power)
            mm = model_for(m, g.formulation)
            terms = [float(v) for t in g.transitions.values() for v in impulse_powers(mm, t)]
        else:
            terms = [t.work_by_joint[j] for t in g.transitions.values() for j in m.joints]
        parts = g.metrics["actuator_work_parts"]
        smooth = sum(parts[lab] for lab in ("2", "4") if lab in parts)
        if cost in ("actuator_work", "absolute_power"):
            half = [0.5 * contact_work(m, t) for t in g.transitions.values() if t.foot is not None]
            smooth += sum(half)
            terms += half
    else:
        terms = [t.kinetic_energy_change for t in g.transitions.values()]
        terms += [m.kinetic_energy(p.q1, p.qd1) - m.kinetic_energy(p.q0, p.qd0)
                  for lab, p in g.phases.items() if lab in ("2", "4")]
        smooth = 0.0
    return smooth / weight_sl, np.asarray(terms, dtype=float) / weight_sl


class _Problem:
    """The stride as SLSQP sees it, in epigraph form: variables ``y = (z, s)`` (``z`` the free
    decision variables in units of :data:`SCALES`, ``s`` one slack per absolute value the cost
    sums, :func:`cost_terms`); objective ``smooth(z) + sum(s)``; constraints every check's
    margin and ``s >= |term(z)|`` as two smooth inequalities (so a term crossing zero is no
    kink). Evaluations memoised, derivatives in ``z`` exact (``exact``) or by forward
    differences (those in ``s`` are exact), the evaluation budget and the best feasible stride seen."""

    def __init__(self, m, speed, sf, x0, free, scale, form, table, samples_per_step, budget, t0, epigraph=True,
                 exact=False):
        self.m, self.speed, self.sf, self.form, self.table = m, speed, sf, form, table
        self.epigraph, self.exact = epigraph, exact
        self.x0, self.free, self.scale = x0, free, scale
        self.samples, self.budget, self.t0 = samples_per_step, budget, t0
        self.count = 0
        self.nz = int(free.sum())
        self.nt = 0  # cost terms (set from the start's evaluation)
        self.keys: list[tuple[str, str, str]] | None = None
        self.memo: dict[bytes, tuple[float, np.ndarray, np.ndarray, GaitResult]] = {}
        self.best: GaitResult | None = None
        self.history: list[dict] = []
        self.last = (math.nan, None)

    def full(self, z: np.ndarray) -> np.ndarray:
        x = self.x0.copy()
        x[self.free] = self.x0[self.free] + np.asarray(z, dtype=float) * self.scale[self.free]
        return x

    def stride(self, z: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, GaitResult]:
        """``(smooth, terms, margins, gait)`` at ``z`` (memoised; counts against the budget)."""
        x = self.full(z)
        key = x.tobytes()
        hit = self.memo.get(key)
        if hit is not None:
            return hit
        if self.count >= self.budget:
            raise Stop
        self.count += 1
        g = evaluate_gait(self.m, self.speed, self.sf, x, table=self.table, samples_per_step=self.samples,
                          formulation=self.form)
        by_key = {(c.name, c.where, c.side): margin(c) for c in g.constraint_values}
        if self.keys is None:
            self.keys = sorted(by_key)
        if g.complete:
            # (the direct form: the cost of transport itself, its absolute values seen as kinks)
            smooth, terms = cost_terms(self.m, g) if self.epigraph else (float(g.cost_of_transport), np.zeros(0))
            c = np.array([by_key.get(k, INCOMPLETE_MARGIN) for k in self.keys]) - MARGIN
            self.last = (smooth, terms)
        else:  # the line search is sent back: every check counts as violated
            smooth = self.last[0] if math.isfinite(self.last[0]) else 1e3
            terms = self.last[1] if self.last[1] is not None else np.zeros(self.nt)
            c = np.full(len(self.keys), INCOMPLETE_MARGIN - MARGIN)
        if g.feasible and (self.best is None or g.cost_of_transport < self.best.cost_of_transport):
            self.best = g
            self.history.append({"evaluation": self.count, "cost_of_transport": g.cost_of_transport,
                                 "wall_time": time.perf_counter() - self.t0})
        out = (smooth, terms, c, g)
        self.memo[key] = out
        return out

    def exact_derivatives(self, g: GaitResult) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``d smooth/dz, d terms/dz, d margins/dz`` from the stride's exact gradients
        (:func:`pinospine.stride_gradients.stride_gradients` of the evaluated stride, computed
        only where SLSQP asks for derivatives; the epigraph form's pieces as :func:`cost_terms`
        adds them up)."""
        from .constraints import CONSTRAINTS
        from .stride_gradients import gradient_keys, stride_gradients

        m = self.m
        gr = stride_gradients(m, g)  # (it applies the stride's torque mapping)
        dz = self.scale[self.free]

        def on_z(v):
            return np.asarray(v, dtype=float)[..., self.free] * dz

        weight_sl = m.total_mass * GRAVITY * g.stride_length
        if not self.epigraph:
            dsmooth, dterms = on_z(gr["cost_of_transport"]), np.zeros((0, self.nz))
        elif g.formulation.cost == "absolute_power_ankle":
            rows = [gr[f"power:{lab}:{j}"] for lab in g.transitions for j in m.joints]
            feet = [lab for lab, t in g.transitions.items() if t.foot is not None]
            rows += [gr[f"power:{lab}:ankle"] for lab in feet]
            half = [0.5 * gr[f"foot_work:{lab}"] for lab in feet]
            smooth = sum((gr[f"stance_work:{lab}"] for lab in ("2", "4") if f"stance_work:{lab}" in gr),
                         np.zeros(len(g.decision))) + sum(half)
            rows += half
            dsmooth, dterms = on_z(smooth) / weight_sl, on_z(np.array(rows)) / weight_sl
        elif g.formulation.cost in ("actuator_work", "joint_work", "absolute_power"):
            piece = "power" if g.formulation.cost == "absolute_power" else "work"
            rows = [gr[f"{piece}:{lab}:{j}"] for lab in g.transitions for j in m.joints]
            smooth = sum((gr[f"stance_work:{lab}"] for lab in ("2", "4") if f"stance_work:{lab}" in gr),
                         np.zeros(len(g.decision)))
            if g.formulation.cost in ("actuator_work", "absolute_power"):
                half = [0.5 * gr[f"contact_work:{lab}"] for lab, t in g.transitions.items() if t.foot is not None]
                smooth = smooth + sum(half)
                rows += half
            dsmooth, dterms = on_z(smooth) / weight_sl, on_z(np.array(rows)) / weight_sl
        else:
            rows = [gr[f"kinetic_energy_change:{lab}"] for lab in g.transitions]
            rows += [gr[f"kinetic_energy_change:{lab}"] for lab in ("2", "4")]
            dsmooth, dterms = np.zeros(self.nz), on_z(np.array(rows)) / weight_sl
        by_key = {}
        for c, key in zip(g.constraint_values, gradient_keys(g.constraint_values), strict=True):
            grad = gr.get(key)
            if grad is not None:
                sign = 1.0 if c.side == "lower" else -1.0
                by_key[(c.name, c.where, c.side)] = sign * on_z(grad) / CONSTRAINTS[c.name].scale_at(c.bound)
        zero = np.zeros(self.nz)
        dc = np.array([by_key.get(k, zero) for k in self.keys]) if self.keys else np.zeros((0, self.nz))
        return dsmooth, dterms, dc

    def values(self, y: np.ndarray) -> tuple[float, np.ndarray]:
        y = np.asarray(y, dtype=float)
        z, s = y[:self.nz], y[self.nz:]
        smooth, terms, c, _ = self.stride(z)
        return smooth + float(s.sum()), np.concatenate([c, s - terms, s + terms])

    def derivatives(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        y = np.asarray(y, dtype=float)
        z = y[:self.nz]
        f0, t0, c0, _ = self.stride(z)
        nz, nt, nc = self.nz, self.nt, len(c0)
        df = np.zeros(nz + nt)
        dc = np.zeros((nc + 2 * nt, nz + nt))
        df[nz:] = 1.0
        eye = np.eye(nt)
        dc[nc:nc + nt, nz:] = eye
        dc[nc + nt:, nz:] = eye
        g0 = self.stride(z)[3]
        exact = None
        if self.exact and g0.complete:  # the stride's exact gradients (a singular solve: differences)
            try:
                exact = self.exact_derivatives(g0)
            except np.linalg.LinAlgError:
                exact = None
        if exact is not None:
            dsmooth, dterms, dcz = exact
            df[:nz] = dsmooth
            dc[:nc, :nz] = dcz
            if nt:
                dc[nc:nc + nt, :nz] = -dterms
                dc[nc + nt:, :nz] = dterms
            return df, dc
        for i in range(nz):
            zi = z.copy()
            zi[i] += STEP
            sign = 1.0
            if zi[i] > self.zhi[i]:  # at the upper bound: the backward difference
                zi[i], sign = z[i] - STEP, -1.0
            fi, ti, ci, gi = self.stride(zi)
            if sign > 0 and not gi.complete and z[i] - STEP >= self.zlo[i]:  # step back
                zi[i], sign = z[i] - STEP, -1.0
                fi, ti, ci, gi = self.stride(zi)
            df[i] = sign * (fi - f0) / STEP
            dc[:nc, i] = sign * (ci - c0) / STEP
            dt = sign * (ti - t0) / STEP
            dc[nc:nc + nt, i] = -dt
            dc[nc + nt:, i] = dt
        return df, dc


def refine_gait(model, speed: float, stride_frequency: float, x, *, formulation=None, budget: int = BUDGET,
                table: FixedPointTable | None = None, samples_per_step: int = 1,
                optimise_torques: bool = True, absolute: str | None = None,
                gradients: str | None = None) -> Refinement:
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
    absolute : {"epigraph", "direct"}, optional
        How the absolute values the cost of transport sums are treated (default
        :data:`ABSOLUTE`): ``"epigraph"``, one slack per term and two smooth inequalities
        (:func:`cost_terms`); ``"direct"``, the cost itself, each absolute value a kink.
    gradients : {"exact", "differences"}, optional
        How the derivatives are had (default :data:`GRADIENTS`): ``"exact"``, the exact
        gradients of the stride SLSQP differentiates at (:func:`pinospine.stride_gradients`;
        a stride that does not complete, or a singular solve in them, falls back to
        differences); ``"differences"``, forward differences (one evaluation per free variable).

    Returns
    -------
    Refinement
    """
    m = load_model(model)
    absolute = ABSOLUTE if absolute is None else absolute
    if absolute not in ABSOLUTE_FORMS:
        raise PinospineError(f"absolute must be one of {', '.join(map(repr, ABSOLUTE_FORMS))}; got {absolute!r}")
    gradients = GRADIENTS if gradients is None else gradients
    if gradients not in GRADIENT_METHODS:
        raise PinospineError(f"gradients must be one of {', '.join(map(repr, GRADIENT_METHODS))}; got {gradients!r}")
    if absolute == "chained":
        return _chained(m, speed_stride=(speed, stride_frequency), x=x, formulation=formulation, budget=budget,
                        table=table, samples_per_step=samples_per_step, optimise_torques=optimise_torques,
                        gradients=gradients)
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
    prob = _Problem(m, speed, sf, x0, free, scale, form, table, samples_per_step, int(budget), t0,
                    epigraph=absolute == "epigraph", exact=gradients == "exact")
    prob.zlo, prob.zhi = (lo[free] - x0[free]) / scale[free], (hi[free] - x0[free]) / scale[free]
    z0 = np.zeros(int(free.sum()))
    try:
        _, terms0, _, g0 = prob.stride(z0)
    except Stop:  # pragma: no cover - a budget of one evaluation
        return Refinement(start, start, False, prob.count, 0, "budget", time.perf_counter() - t0)
    if g0.complete:  # the slacks start at the start's terms' absolute values
        prob.nt, s0 = len(terms0), np.abs(terms0)
    else:  # a start that does not complete: its terms are unknown, so this refinement is direct
        prob.nt, s0, prob.epigraph = 0, np.zeros(0), False
    zb = list(zip(prob.zlo, prob.zhi, strict=True)) + [(0.0, None)] * prob.nt
    z0 = np.concatenate([z0, s0])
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
                       options={"maxiter": MAX_ITERATIONS_EXACT if gradients == "exact" else MAX_ITERATIONS,
                                "ftol": FTOL}, callback=count)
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


def _chained(m, speed_stride, x, formulation, budget, table, samples_per_step, optimise_torques,
             gradients="differences") -> Refinement:
    """Half the budget in the direct form, the rest in epigraph form from where it ended."""
    speed, sf = speed_stride
    if isinstance(budget, bool) or not isinstance(budget, int | np.integer) or budget < 2:
        raise PinospineError(f"budget must be an integer number of evaluations >= 2 (chained), got {budget!r}")
    kw = {"formulation": formulation, "table": table, "samples_per_step": samples_per_step,
          "optimise_torques": optimise_torques, "gradients": gradients}
    first = refine_gait(m, speed, sf, x, budget=int(budget) // 2, absolute="direct", **kw)
    rest = max(int(budget) - first.evaluations, 1)
    second = refine_gait(m, speed, sf, first.gait.decision, budget=rest, absolute="epigraph", **kw)
    gait = first.gait
    if second.gait.feasible and (not gait.feasible or second.gait.cost_of_transport < gait.cost_of_transport):
        gait = second.gait
    start = first.start
    improved = gait.feasible and (not start.feasible or gait.cost_of_transport < start.cost_of_transport)
    history = tuple(first.history) + tuple(dict(h, evaluation=h["evaluation"] + first.evaluations)
                                           for h in second.history)
    return Refinement(gait, start, bool(improved), first.evaluations + second.evaluations,
                      first.iterations + second.iterations, f"direct: {first.status}; epigraph: {second.status}",
                      first.wall_time + second.wall_time, history)


__all__ = ["BOX", "BUDGET", "GRADIENTS", "GRADIENT_METHODS", "MARGIN", "Refinement", "cost_terms", "refine_gait",
           "variable_scales"]
