"""Gait search by simulated annealing (§3.2.2-3.2.6): two stages with ``scipy.optimize.dual_annealing``.

Stage 1 (``"selection"``) minimises the gait-selection objective SM (eq. 3.10) from a seed,
with the angle bounds at +-40 deg around it for the first half of its budget and +-20 deg
around the best point found for the second half (§3.2.5). Stage 2 (``"optimisation"``)
minimises the cost of transport among feasible gaits within +-2.5 deg of the stage-1 best,
the two stance torques included when ``optimise_torques``.

Infeasible points are ranked, not rejected: the penalty grows with the normalised amount by
which constraints are exceeded (:attr:`GaitResult.violation_measure`), and strides that do not
even complete (a fixed point that fails, a negative duration) rank behind every complete one.
So both stages move towards feasibility first and optimise within it.

Reproducibility: the annealer's random generator is seeded with ``rng``, and each search uses
its own in-memory fixed-point table (pass ``table=`` to share a persistent one — faster, but
warm starts may then change the last digits of a result), so the same inputs and ``rng`` give
the same result.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import dual_annealing

from . import _checks
from .decision import (
    decision_bounds,
    decision_size,
    default_seed,
    default_torques,
    library_entries,
    timed_candidates,
    torque_limit,
    with_timing,
)
from .errors import PinospineError
from .fixed_point_table import FixedPointTable
from .formulation import DEFAULT, Formulation
from .formulation import formulation as make_formulation
from .gait import evaluate_gait
from .models import load_model
from .objective import BudgetedObjective, Stop
from .records import GaitResult

BUDGETS = {"quick": (300, 150), "standard": (3000, 1500), "paper": (20000, 10000)}
INCOMPLETE = 1e9  # objective offset of strides that do not complete
INFEASIBLE = 1e6  # objective offset of complete but infeasible strides
STUDY_SPEEDS = (6.0, 9.0)  # m/s, the dissertation's range


def budget_split(budget) -> tuple[int, int]:
    """Evaluations of (stage 1, stage 2) for a named budget or a total count."""
    if isinstance(budget, str):
        if budget not in BUDGETS:
            raise PinospineError(f"budget must be one of {', '.join(BUDGETS)} or a positive integer; got {budget!r}")
        return BUDGETS[budget]
    if isinstance(budget, bool) or not isinstance(budget, int | np.integer) or budget < 4:
        raise PinospineError(f"budget must be one of {', '.join(BUDGETS)} or an integer >= 4; got {budget!r}")
    first = int(round(budget * 2 / 3))
    return first, int(budget) - first


def penalised(g: GaitResult, value: float) -> float:
    """Objective of a gait: ``value`` when feasible, else ranked by how infeasible it is."""
    if not g.complete:
        return INCOMPLETE + 1e3 * g.violation_measure
    if not g.feasible:
        return INFEASIBLE + 1e3 * g.violation_measure + min(value, 1e5) * 1e-3
    return value


@dataclass
class SearchResult:
    """Outcome of :func:`search_gait`.

    Attributes
    ----------
    best : GaitResult
        The final gait: stage 2's best, or the lowest-CoT feasible gait stage 1 evaluated when
        that is cheaper.
    x : ndarray
        Its decision vector (with the two stance torques appended).
    stages : dict
        ``{"selection": GaitResult, "optimisation": GaitResult}``.
    history : list of dict
        One entry per improvement: ``stage``, ``evaluation``, ``objective``, ``feasible``,
        ``cost_of_transport``, ``wall_time``.
    evaluations : int
        Gait evaluations made.
    wall_time : float
        s.
    seed_origin : str
        Which seed started stage 1 (``builtin``, ``library``, ``constructive``, ``given`` or
        ``neighbour``).
    stage_evaluations : dict
        Evaluations per stage (``selection``, ``optimisation`` and, refined, ``refinement``).
    formulation : Formulation
    refinement : dict or None
        With ``refine``: ``evaluations``, ``iterations``, ``status``, ``improved`` and
        ``cost_of_transport_before`` (:func:`pinospine.refine_gait`).
    """

    best: GaitResult
    x: np.ndarray
    stages: dict[str, GaitResult]
    history: list[dict] = field(default_factory=list)
    evaluations: int = 0
    wall_time: float = 0.0
    seed_origin: str = "builtin"
    stage_evaluations: dict[str, int] = field(default_factory=dict)
    formulation: Formulation = DEFAULT
    refinement: dict | None = None  # refine=...: evaluations, iterations, status, improved, CoT before


class _Objective(BudgetedObjective):
    """A search stage's objective: a gait's penalised ``value`` under the stage's budget and
    mask; records every improvement in the history, remembers the lowest-CoT feasible gait
    seen whatever the objective, and drives the progress bar."""

    def __init__(self, m, speed, sf, table, value: Callable[[GaitResult], float], stage: str, budget: int,
                 history: list, t0: float, progress, samples_per_step: int, fixed: np.ndarray | None = None,
                 mask: np.ndarray | None = None, formulation: Formulation = DEFAULT):
        super().__init__(self._evaluate, budget, fixed, mask)
        self.m, self.speed, self.sf, self.table = m, speed, sf, table
        self.formulation, self.gait_value, self.stage = formulation, value, stage
        self.history, self.t0, self.progress = history, t0, progress
        self.samples = samples_per_step
        self.best_feasible_cot: GaitResult | None = None  # lowest-CoT feasible gait seen, whatever the objective

    @property
    def best(self) -> GaitResult | None:
        return self.best_result

    def _evaluate(self, x: np.ndarray) -> tuple[float, GaitResult]:
        g = evaluate_gait(self.m, self.speed, self.sf, x, table=self.table, samples_per_step=self.samples,
                          formulation=self.formulation)
        f = penalised(g, self.gait_value(g))
        if g.feasible and (self.best_feasible_cot is None
                           or g.cost_of_transport < self.best_feasible_cot.cost_of_transport):
            self.best_feasible_cot = g
        return f, g

    def improved(self, f: float, x: np.ndarray, g: GaitResult) -> None:
        self.history.append({"stage": self.stage, "evaluation": self.count, "objective": f,
                             "feasible": g.feasible, "cost_of_transport": g.cost_of_transport,
                             "violation_measure": g.violation_measure, "wall_time": time.perf_counter() - self.t0})

    def __call__(self, z: np.ndarray) -> float:
        f = super().__call__(z)
        if self.progress is not None:
            self.progress.update(1)
            self.progress.set_postfix_str(f"{self.stage} best {self.best_f:.4g}", refresh=False)
        return f


def _anneal(obj: _Objective, bounds, x0, rng: np.random.Generator, maxfun: int) -> None:
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    x0 = np.clip(np.asarray(x0, dtype=float), lo, hi)
    span = hi - lo
    free = span > 0
    if not np.any(free):
        obj(x0)
        return
    # dual_annealing needs non-degenerate bounds; a fixed variable stays at x0
    obj_inner = obj
    if not np.all(free):
        fixed = x0.copy()

        def obj_inner(z):
            x = fixed.copy()
            x[free] = z
            return obj(x)

        bounds = [b for b, f in zip(bounds, free, strict=True) if f]
        x0 = x0[free]
    try:
        dual_annealing(obj_inner, bounds, x0=x0, maxfun=maxfun, rng=rng, no_local_search=True,
                       maxiter=10 ** 6)
    except Stop:
        pass


def search_gait(model, speed: float, stride_frequency: float, seed=None, budget="quick", rng: int = 0,
                optimise_torques: bool = True, progress: bool = True, *, table: FixedPointTable | None = None,
                active_torques: dict | None = None, samples_per_step: int = 1, constructive: bool = False,
                formulation=None, timing: str | None = None, torque_mapping: str | None = None,
                joint_limits: bool | None = None, force_limit: float | None = None, cost: str | None = None,
                refine: bool | int = True, min_stance: float | None = None) -> SearchResult:
    """Search a bounding gait at one speed and stride frequency.

    Parameters
    ----------
    model : QuadrupedModel or str
    speed, stride_frequency : float
        m/s and 1/s.
    seed : array_like, GaitResult, list of them, or None
        Extra starting decision vector(s). The built-in symmetric seeds
        (:func:`pinospine.default_seed`) and the nearest shipped seed of the model
        (:func:`pinospine.decision.library_seeds`) are always candidates; the candidate with the
        lowest stage-1 objective starts the search.
    budget : {"quick", "standard", "paper"} or int
        Gait evaluations: quick 300 + 150, standard 3000 + 1500, paper 20000 + 10000, or a
        total split 2:1 between the stages.
    rng : int
        Seed of the annealer's random generator.
    optimise_torques : bool
        Stage 2 also varies the two stance torques within +-60 N*m (a derived robot: its
        bound at dynamic similarity, :func:`pinospine.physical_limits`).
    progress : bool
        Show a progress bar (tqdm) on stderr.
    table : FixedPointTable, optional
        Shared fixed-point table (default: a private in-memory one, for reproducibility).
    active_torques : dict, optional
        Starting stance torques ``{"hip_rear", "hip_front"}`` (default -60, -45 N*m; a derived
        robot's scaled by ``M g L``).
    constructive : bool
        Also build a seed stance-first with :func:`pinospine.seeding.constructive_seed`
        (about 1-3 minutes; finds feasible gaits where the other seeds are far from it).
    formulation, timing, torque_mapping, joint_limits, force_limit, cost, min_stance
        The modelling choices (:func:`pinospine.evaluate_gait`, :mod:`pinospine.formulation`).
        Seeds in either decision layout are converted to the formulation's (free timing: the
        mean-speed timing of their waypoints).
    refine : bool or int
        After the annealing, refine the best gait locally (:func:`pinospine.refine_gait`,
        SLSQP on the cost of transport under every feasibility check, with the stride's exact
        gradients); True (default) uses :data:`pinospine.refinement.BUDGET` evaluations, an
        integer that many, False ends with the annealing. Refining is the default because
        it was measured to win: at the 12 convergence points annealing alone at the standard
        budget lands a median 3.9-10 times above the best found, quick annealing + refinement
        within 1 % of it in 33 of 36 searches (docs/search.md).

    Returns
    -------
    SearchResult
    """
    m = load_model(model)
    speed = _checks.positive("speed", speed)
    sf = _checks.positive("stride_frequency", stride_frequency)
    if isinstance(rng, bool) or not isinstance(rng, int | np.integer) or rng < 0:
        raise PinospineError(f"rng must be a non-negative integer seed, got {rng!r}")
    if not STUDY_SPEEDS[0] / 2 <= speed <= STUDY_SPEEDS[1] * 1.5:
        import warnings

        warnings.warn(f"speed {speed:g} m/s is far outside the {STUDY_SPEEDS[0]:g}-{STUDY_SPEEDS[1]:g} m/s the "
                      "study covers; the seeds and bounds were not made for it", UserWarning, stacklevel=2)
    n1, n2 = budget_split(budget)
    if isinstance(refine, bool):
        n_refine = 0 if not refine else None
    elif isinstance(refine, int | np.integer) and refine > 0:
        n_refine = int(refine)
    else:
        raise PinospineError(f"refine must be True, False or a positive number of evaluations, got {refine!r}")
    form = make_formulation(formulation, timing=timing, torque_mapping=torque_mapping, joint_limits=joint_limits,
                            cost=cost,
                            force_limit=... if force_limit is None else force_limit,
                            min_stance=... if min_stance is None else min_stance)
    torques = default_torques(m)  # DEFAULT_TORQUES; a derived robot's scaled by M g L (docs/robots.md)
    if active_torques:
        torques.update(_checks.torques("active_torques", active_torques, ("hip_rear", "hip_front")))
    base = decision_size(m, timing=form.timing)
    candidates = _seeds(m, speed, sf, seed, torques, base, form)
    if constructive:
        from .seeding import constructive_seed

        built = constructive_seed(m, speed, sf, rng=int(rng), formulation=form).x
        candidates.append(("constructive", with_timing(m, speed, sf, built,
                                                        form.timing)))
    table = table if table is not None else FixedPointTable(None)
    t0 = time.perf_counter()
    history: list[dict] = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n1 + n2 + len(candidates), desc=f"{m.name} {speed:g} m/s {sf:g}/s", unit="eval",
                   leave=False)
    try:
        sel = _Objective(m, speed, sf, table, lambda g: g.selection_objective, "selection", n1 + len(candidates),
                         history, t0, bar, samples_per_step, formulation=form)
        scored = [(sel(x), origin, x) for origin, x in candidates]
        _, origin, x0 = min(scored, key=lambda s: s[0])
        gen = np.random.default_rng(rng)
        sl = speed / sf
        torque_idx = np.arange(base, base + 2)
        mask = np.ones(base + 2, dtype=bool)
        mask[torque_idx] = False  # stage 1 keeps the torques fixed (hand-tuned in §3.1.9)
        sel.fixed, sel.mask = x0.copy(), mask
        half = max(1, n1 // 2)
        b40 = decision_bounds(m, x0[:base], 40.0, stride_length=sl, timing_range=0.5)
        _anneal(sel, b40, x0[mask], gen, half)
        centre = sel.best.decision if sel.best is not None else x0
        centre = _with_torques(centre, x0, base)
        sel.fixed = centre.copy()
        sel.budget = n1 + len(candidates)
        b20 = decision_bounds(m, centre[:base], 20.0, stride_length=sl, timing_range=0.25)
        _anneal(sel, b20, centre[mask], gen, n1 - half)
        stage1 = sel.best
        x1 = _with_torques(stage1.decision, centre, base)
        opt = _Objective(m, speed, sf, table, lambda g: g.cost_of_transport, "optimisation", n2, history, t0, bar,
                         samples_per_step, formulation=form)
        b25 = decision_bounds(m, x1, 2.5, foot_range=0.05, stride_length=sl, timing_range=0.05)
        if not optimise_torques:
            b25[base] = (x1[base], x1[base])
            b25[base + 1] = (x1[base + 1], x1[base + 1])
        else:
            b25[base] = b25[base + 1] = (-torque_limit(m), torque_limit(m))
        opt(x1)  # stage 2 starts from the stage-1 best
        _anneal(opt, b25, x1, gen, n2)
    finally:
        if bar is not None:
            bar.close()
    stage2 = opt.best
    # stage 2 re-scored stage 1's best with the CoT objective first, so it is never worse in
    # that objective. Stage 1 ranks by SM, not CoT, so a feasible gait it passed on the way may
    # be cheaper than everything near its SM-best: the final gait is the cheaper of the two.
    # It is re-evaluated with dense trajectories for the record.
    passed = sel.best_feasible_cot
    if passed is not None and penalised(passed, passed.cost_of_transport) < penalised(stage2, stage2.cost_of_transport):
        stage2 = passed
    best_x = _with_torques(stage2.decision, x1, base)
    final = evaluate_gait(m, speed, sf, best_x, table=table, samples_per_step=4, formulation=form)
    first = evaluate_gait(m, speed, sf, x1, table=table, samples_per_step=4, formulation=form)
    counts = {"selection": sel.count, "optimisation": opt.count}
    refinement = None
    if n_refine != 0:
        from .refinement import BUDGET, refine_gait

        ref = refine_gait(m, speed, sf, best_x, formulation=form, budget=n_refine or BUDGET, table=table,
                          samples_per_step=samples_per_step, optimise_torques=optimise_torques)
        counts["refinement"] = ref.evaluations
        refinement = {"evaluations": ref.evaluations, "iterations": ref.iterations, "status": ref.status,
                      "improved": ref.improved, "cost_of_transport_before": final.cost_of_transport}
        for h in ref.history:
            history.append({"stage": "refinement", "evaluation": sel.count + opt.count + h["evaluation"],
                            "objective": h["cost_of_transport"], "feasible": True,
                            "cost_of_transport": h["cost_of_transport"], "violation_measure": 0.0,
                            "wall_time": time.perf_counter() - t0 - ref.wall_time + h["wall_time"]})
        if ref.improved:
            final = ref.gait
            best_x = _with_torques(final.decision, best_x, base)
    return SearchResult(best=final, x=best_x, stages={"selection": first, "optimisation": final}, history=history,
                        evaluations=sum(counts.values()), wall_time=time.perf_counter() - t0, seed_origin=origin,
                        stage_evaluations=counts, formulation=form, refinement=refinement)


def _with_torques(x, reference, base) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if len(x) == base + 2:
        return x.copy()
    return np.concatenate([x, np.asarray(reference, dtype=float)[base:base + 2]])


def _seeds(m, speed, sf, seed, torques, base, form: Formulation) -> list[tuple[str, np.ndarray]]:
    """The search's candidate starts, every one in ``form``'s layout with the torques (``base``
    values and two torques). The legacy built-in seeds are always candidates (a formulation
    without joint ranges reproduces the searches made before they existed); with joint ranges
    the built-in seeds whose fore knee points back are added. Seeds found at another point
    (shipped ones, neighbours' ``("neighbour@SPEED,SF", x)`` or ``("neighbour", x, (speed,
    sf))``) get this point's timing (:func:`pinospine.decision.timed_candidates`)."""
    tq = np.array([torques["hip_rear"], torques["hip_front"]])
    knees = (False, True) if form.joint_limits else (False,)
    out = [("builtin", np.concatenate([default_seed(m, speed, sf, extended_share=share, timing=form.timing,
                                                    anatomical_knees=anatomical), tq]))
           for anatomical in knees for share in (0.2, 0.5)]
    for e in library_entries(m, speed, sf, form):
        out += [("library", x) for x in timed_candidates(m, speed, sf, e["decision"], form.timing,
                                                         at=(e["speed"], e["stride_frequency"]))]
    if seed is None:
        return _long_enough_stances(m, out, form)
    items = seed if isinstance(seed, list) else [seed]
    legacy = decision_size(m)
    for item in items:
        origin, at = "given", None
        if isinstance(item, tuple) and len(item) in (2, 3) and isinstance(item[0], str):
            origin, item = item[0], item[1]
        if isinstance(item, GaitResult):
            at = (item.speed, item.stride_frequency)
            item = item.decision
        x = np.asarray(item, dtype=float)
        if x.ndim != 1 or len(x) not in (legacy, legacy + 2, legacy + 3, legacy + 5) or not np.all(np.isfinite(x)):
            raise PinospineError(f"seed must be a finite decision vector of {legacy} or {legacy + 2} values "
                                 f"(mean-speed layout) or {legacy + 3} or {legacy + 5} (free timing), got shape "
                                 f"{x.shape}")
        if origin.startswith("neighbour@"):
            try:
                at = tuple(float(v) for v in origin.split("@", 1)[1].split(","))
            except ValueError:
                at = None
        for c in timed_candidates(m, speed, sf, x, form.timing, at=at):
            out.append((origin, _with_torques(c, tq, base) if len(c) == base + 2 else np.concatenate([c, tq])))
    return _long_enough_stances(m, out, form)


def _long_enough_stances(m, candidates: list[tuple[str, np.ndarray]], form: Formulation):
    """With free timing and a shortest stance (``form.min_stance``), each candidate whose T2 or
    T4 is shorter gets a copy with them raised to it (origin ``...+stance``; the gathered flight
    gives up the time; a neighbour's keeps its ``@SPEED,SF`` last): the search's timing bounds
    are relative to its start, so a seed with 10 ms stances could not otherwise reach a 60 ms
    bound."""
    if form.min_stance is None or form.timing != "free":
        return candidates
    i = decision_size(m)  # timing.T2, timing.T4 follow the mean-speed layout's values
    out = list(candidates)
    for origin, x in candidates:
        if min(x[i], x[i + 1]) < form.min_stance:
            y = x.copy()
            y[i], y[i + 1] = max(x[i], form.min_stance), max(x[i + 1], form.min_stance)
            head, at, where = origin.partition("@")
            out.append((f"{head}+stance{at}{where}", y))
    return out
