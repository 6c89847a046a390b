"""Speed x stride-frequency sweeps: a grid of gait searches, stored point by point.

Points run in a local process pool (every core by default) or, with ``scheduler``, on a Dask
distributed cluster. Workers only compute; the coordinating process writes each finished
point to the :class:`~pinospine.store.ResultStore` in one transaction, so a killed sweep
loses only its points in progress and a rerun resumes. Points are taken nearest-first from
the grid's reference point, and each point is seeded with the built-in seeds plus the best
gait of the nearest point already finished in the same store (§3.2.3: most new points came
from a neighbour's solution).

With several workers, the last ``2 x workers`` points are taken longest-first instead (a
point's cost at a given budget grows with its stride period ``1 / SF``: measured, 3.3 s at
1.8 /s and 6.5 s at 1.1 /s, rigid, budget 300), so that the sweep does not end on one long
point while the other workers idle (the classic longest-processing-time rule for the tail;
the points before it keep the nearest-first order their seeds rely on). On Linux the pool
forks its workers from the coordinating process when that has a single thread (they start in
~0.05 s with pinospine already imported, against ~0.8 s spawned), else it spawns them.
"""

from __future__ import annotations

import json
import math
import os
import time
import uuid
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field, replace
from pathlib import Path

from . import _checks
from .continuation import (
    NEIGHBOUR_RADIUS,
    Frontier,
    PointPolicy,
    feasible_neighbours,
    neighbour_radius,
    neighbour_seeds,
    neighbours_of,
)
from .errors import PinospineError
from .formulation import DEFAULT, Formulation
from .formulation import formulation as make_formulation
from .models import BUILTIN_MODELS
from .robots import model_names
from .store import STAGES, ResultStore, claim_owner, search_rows

# the grid (re-exported: pinospine.sweep.grid, PRESETS, ... keep working)
from .sweep_grid import (  # noqa: F401
    MAX_POINTS,
    PAPER_FREQUENCIES,
    PAPER_SPEEDS,
    PRESETS,
    REFERENCE,
    SweepPoint,
    _kind,
    _scale,
    grid,
    parse_grid,
    reference,
)


@dataclass
class SweepReport:
    """What a sweep did: ``done`` (computed now, one entry per search of a point, retries
    included), ``skipped`` (already stored), ``failed`` (crashed), ``retried`` (infeasible
    points searched again after a neighbour became feasible)."""

    db: str
    done: list[dict] = field(default_factory=list)
    skipped: list[SweepPoint] = field(default_factory=list)
    failed: list[tuple[SweepPoint, str]] = field(default_factory=list)
    wall_time: float = 0.0
    formulation: Formulation = DEFAULT
    retried: list[SweepPoint] = field(default_factory=list)
    pending: list[SweepPoint] = field(default_factory=list)


def run_point(model: str, speed: float, stride_frequency: float, budget, rng: int, seeds: list,
              optimise_torques: bool = True, constructive: bool = False, formulation=None,
              policy: PointPolicy | None = None) -> list[dict]:
    """Search one point and return its store rows (runs in a worker process).

    With a ``policy`` the point is searched rung by rung of its budget ladder (annealer seed
    ``policy.rng + attempt``) until a feasible gait is found; the best attempt (feasible first,
    then the lowest cost of transport, else the least violation measure) gives the rows, which
    record every attempt. Without one, one search at ``budget`` and ``rng``."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from .search import search_gait

    if policy is None:
        policy = PointPolicy(budgets=(budget,), rng=rng, constructive="always" if constructive else "never")
    has_feasible_seed = any(isinstance(s, tuple) and s[0].startswith("neighbour") and len(s) == 3 and s[2]
                            for s in seeds)
    seeds = [(s[0], s[1]) if isinstance(s, tuple) else s for s in seeds]
    t0 = time.perf_counter()
    attempts, best, evaluations = [], None, 0
    for i, b in enumerate(policy.budgets):
        cons = policy.constructive == "always" or (policy.constructive == "fallback" and not has_feasible_seed
                                                   and i == len(policy.budgets) - 1)
        r = search_gait(model, speed, stride_frequency, seed=seeds or None, budget=b, rng=policy.rng + i,
                        optimise_torques=optimise_torques, progress=False, constructive=cons,
                        formulation=formulation, refine=policy.refine)
        evaluations += r.evaluations
        g = r.best
        label = f"{b}+refine" if policy.refine else str(b)
        attempts.append({"budget": label, "rng": policy.rng + i, "seed_origin": r.seed_origin,
                         "constructive": cons, "evaluations": r.evaluations, "feasible": g.feasible,
                         "cost_of_transport": g.cost_of_transport, "violation_measure": g.violation_measure,
                         "wall_time": r.wall_time})
        if best is None or _better(g, best[0].best):
            best = (r, i)
        if g.feasible:
            break
    r, i = best
    wall = time.perf_counter() - t0
    origin = r.seed_origin
    seed_point = origin.split("@", 1)[1] if origin.startswith("neighbour") and "@" in origin else None
    return search_rows(r, budget=attempts[i]["budget"], rng=policy.rng + i, wall_time=wall,
                       restarts=len(attempts) - 1, seed_point=seed_point, attempts=attempts, evaluations=evaluations)


def _better(g, h) -> bool:
    """Whether gait ``g`` is a better outcome for a point than ``h``."""
    if g.feasible != h.feasible:
        return g.feasible
    if g.feasible:
        return g.cost_of_transport < h.cost_of_transport
    return g.violation_measure < h.violation_measure


def _stored_neighbours(store: ResultStore, model: str, formulation) -> dict[tuple[float, float], dict]:
    """``{(speed, sf): {"feasible", "complete", "decision"}}`` of the stored final rows."""
    out = {}
    for row in store.points(model, with_gait=True, formulation=formulation):
        if row["stage"] != STAGES[-1]:
            continue
        out[(row["speed"], row["stride_frequency"])] = {"feasible": bool(row["feasible"]),
                                                        "complete": bool(row["complete"]),
                                                        "decision": json.loads(row["gait"])["decision"]}
    return out


def _neighbour_seed(store: ResultStore, pt: SweepPoint, formulation=None, radius: float = NEIGHBOUR_RADIUS
                    ) -> tuple[list, set]:
    """Seeds from the stored neighbours of ``pt`` (:func:`pinospine.continuation.neighbour_seeds`,
    within ``radius`` grid steps), each ``(origin, decision, feasible)``, and every feasible
    neighbour stored now."""
    rows = _stored_neighbours(store, pt.model, formulation)
    p = (pt.speed, pt.stride_frequency)
    seeds = neighbour_seeds(rows, p, radius)
    out = [(origin, x, rows[q]["feasible"]) for (origin, x), q in zip(seeds, neighbours_of(rows, p, radius),
                                                                      strict=True)]
    return out, feasible_neighbours(rows, p, radius)


def sweep(models=("rigid", "articulated"), speeds=None, stride_frequencies=None, preset: str = "quick",
          budget=None, db: str | Path = "results.sqlite", workers: int | None = None, scheduler: str | None = None,
          rng: int = 0, optimise_torques: bool = True, progress: bool = True, constructive: bool | str = False,
          *, formulation=None, timing: str | None = None, torque_mapping: str | None = None,
          joint_limits: bool | None = None, force_limit: float | None = None, cost: str | None = None,
          budgets=None,
          max_retries: int | None = None, time_limit: float | None = None, allow_large: bool = False,
          retry_infeasible: bool = False, refine: bool | int = True, min_stance: float | None = None) -> SweepReport:
    """Run (or resume) a sweep and store every finished point in ``db``.

    Parameters
    ----------
    models : iterable of str
        Model names (``"rigid"``, ``"articulated"``, or a derived robot model's such as
        ``"solo12"``: its preset grid and reference point scaled by Froude number, docs/robots.md).
    speeds, stride_frequencies : iterables of float, optional
        The grid (default: the preset's; stride frequencies per model, or a dict model ->
        stride frequencies).
    preset : {"quick", "standard", "paper"}
        quick: 2 points per model at the quick budget; standard and paper: speeds 6-9 m/s by
        0.5, stride frequencies 0.9-3.0 /s (rigid) and 2.2-4.5 /s (articulated), with the
        budget ladders of :data:`PRESETS`.
    budget : str or int, optional
        One search per point at this budget (overrides the preset's ladder).
    db : path
        SQLite results store (created if missing).
    workers : int, optional
        Local worker processes (default: every core).
    scheduler : str, optional
        ``tcp://host:port`` of a Dask distributed scheduler: run there instead.
    rng : int
        Annealer seed of every point's first attempt (attempt ``i`` uses ``rng + i``).
    constructive : bool or {"never", "fallback", "always"}
        Build a seed stance-first (:func:`pinospine.seeding.constructive_seed`; minutes per
        point): True = always; ``"fallback"`` = on the last rung of a point without a feasible
        neighbour; False (default) = the preset's choice (fallback for the standard and paper
        ladders, never for quick or a single ``budget``).
    formulation, timing, torque_mapping, joint_limits, force_limit, cost, min_stance
        The modelling choices (:mod:`pinospine.formulation`); the store keys points by them.
    budgets : sequence, optional
        The escalating per-point budget ladder (:class:`pinospine.continuation.PointPolicy`).
    max_retries : int, optional
        Re-searches of an infeasible point when a neighbour becomes feasible (default: 1 with a
        ladder, 0 with a single ``budget``).
    retry_infeasible : bool
        Search the stored infeasible points of the grid again (with this sweep's ladder and the
        neighbours' gaits as seeds; a better outcome replaces the stored one) instead of
        skipping them: a later, larger-budget chunk of a study.
    allow_large : bool
        Run a grid of more than :data:`MAX_POINTS` points (refused otherwise: a typo in a grid
        spec should not start days of work).
    time_limit : float, optional
        Seconds: no point is started after this (the points in progress finish and are stored;
        the rest stay for a rerun, listed in ``report.pending``). For sweeps split into chunks.
    refine : bool or int
        End every search with the local refinement (:func:`pinospine.refine_gait`; True, the
        default: its default budget, an integer: that many evaluations, False: annealing
        alone); budget labels carry ``+refine``.
    """
    models = tuple(models)
    for mname in models:
        _checks.choice("model", mname, BUILTIN_MODELS + model_names())
    preset = _checks.choice("preset", preset, tuple(PRESETS))
    if budget is not None and budgets is not None:
        raise PinospineError("give budget (one search per point) or budgets (a ladder), not both")
    if budgets is not None:
        ladder = tuple(budgets)
    else:
        ladder = (budget,) if budget is not None else PRESETS[preset]["budgets"]
    if isinstance(constructive, bool):
        constructive = "always" if constructive else ("fallback" if budget is None and budgets is None
                                                       and PRESETS[preset].get("fallback") else "never")
    retries = max_retries if max_retries is not None else (1 if len(ladder) > 1 else 0)
    policy = PointPolicy(budgets=ladder, rng=rng, constructive=constructive, max_retries=retries, refine=refine)
    form = make_formulation(formulation, timing=timing, torque_mapping=torque_mapping, joint_limits=joint_limits,
                            cost=cost,
                            force_limit=... if force_limit is None else force_limit,
                            min_stance=... if min_stance is None else min_stance)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise PinospineError(f"workers must be a positive integer, got {workers!r}")
    points = grid(models, speeds, stride_frequencies, preset)
    if len(points) > MAX_POINTS and not allow_large:
        raise PinospineError(f"the grid has {len(points)} points, more than {MAX_POINTS} (the dissertation's grid has "
                             f"133); pass allow_large=True (CLI: --yes) to run it")
    store = ResultStore(db)
    report = SweepReport(str(db), formulation=form)
    t0 = time.perf_counter()
    todo = []
    stored_infeasible = set()  # the points re-searched because their stored gait is infeasible
    for pt in points:
        row = store.get(pt.model, pt.speed, pt.stride_frequency, formulation=form)
        again = row is not None and retry_infeasible and not row.feasible
        (todo if row is None or again else report.skipped).append(pt)
        if again:
            stored_infeasible.add(pt)
    frontiers = _frontiers(store, points, todo, form)
    nworkers = min(workers or os.cpu_count() or 1, max(len(todo), 1))
    pool = None
    bar = None
    try:
        if not scheduler and nworkers > 1 and len(todo) > 1:
            # the workers start before anything else here starts a thread (the progress bar's
            # monitor), so that they can be forked from a single-threaded process
            pool = _start_pool(nworkers)
        if progress and todo:
            from tqdm import tqdm

            bar = tqdm(total=len(todo), desc="sweep", unit="point")
        run = _Runner(store, frontiers, policy, form, optimise_torques, report, bar)
        run.stored_at_start = stored_infeasible
        if time_limit is not None:
            run.deadline = t0 + _checks.positive("time_limit", time_limit)
        if scheduler:
            run.dask(scheduler)
        else:
            run.local(nworkers, pool)
    finally:
        if bar is not None:
            bar.close()
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
        store.close()
    report.wall_time = time.perf_counter() - t0
    report.pending = [SweepPoint(m, p[0], p[1]) for m, f in frontiers.items() for p in f.pending]
    return report


def _frontiers(store, points, todo, form) -> dict[str, Frontier]:
    """One :class:`Frontier` per model: its pending points and what the store already holds."""
    out = {}
    for mname in dict.fromkeys(p.model for p in points):
        ref = reference(mname)
        pending = [(p.speed, p.stride_frequency) for p in todo if p.model == mname]
        mine = {(p.speed, p.stride_frequency) for p in points if p.model == mname}
        fr = Frontier(ref, pending, grid=mine, radius=neighbour_radius(mine))
        for q, row in _stored_neighbours(store, mname, form).items():  # stored points, on the grid or not
            fr.done[q] = row["feasible"]
        out[mname] = fr
    return out


class _Runner:
    """The coordinator: takes points from the frontiers, submits them, stores what finishes."""

    def __init__(self, store, frontiers, policy, form, optimise_torques, report, bar):
        self.store, self.frontiers, self.policy, self.form = store, frontiers, policy, form
        self.optimise_torques, self.report, self.bar = optimise_torques, report, bar
        self.total = sum(len(f.pending) for f in frontiers.values())
        self.deadline = math.inf
        self.seeded: dict[SweepPoint, set] = {}  # point -> the feasible points its seeds came from
        self.owner = claim_owner()  # this sweep, in the store's claims
        self.deferred: set[SweepPoint] = set()  # points another sweep on the store is computing
        self.stored_at_start: set[SweepPoint] = set()  # todo points already stored (infeasible) at the start
        self._renewed = time.perf_counter()

    def next(self, workers: int) -> SweepPoint | None:
        """The next point: per model in turn, the frontier's choice; the last ``2 x workers``
        points of the sweep longest stride period first (:func:`schedule`)."""
        pending = [(m, p) for m, f in self.frontiers.items() for p in f.pending]
        if not pending or time.perf_counter() > self.deadline:
            return None
        if workers > 1 and len(pending) <= 2 * workers and not any(f.retries for f in self.frontiers.values()):
            mname, p = max(pending, key=lambda mp: 1.0 / mp[1][1])
            fr = self.frontiers[mname]
            fr.pending.remove(p)
            fr.running.add(p)
            return self._claimed(SweepPoint(mname, p[0], p[1]), workers)
        mname = min(self.frontiers, key=lambda m: (not self.frontiers[m].pending,
                                                    len(self.frontiers[m].running)))
        p = self.frontiers[mname].take()
        return self._claimed(SweepPoint(mname, p[0], p[1]), workers)

    def _claimed(self, pt: SweepPoint, workers: int) -> SweepPoint | None:
        """``pt`` if this sweep could claim it and nobody stored it meanwhile, else the next
        point (another sweep computes it: deferred; another sweep finished it: skipped)."""
        p = (pt.speed, pt.stride_frequency)
        fr = self.frontiers[pt.model]
        if not self.store.claim(pt.model, pt.speed, pt.stride_frequency, self.form, self.owner):
            fr.running.discard(p)
            self.deferred.add(pt)
            return self.next(workers)
        if fr.retries.get(p, 0) == 0:
            # The claim is held now, so what the store holds is final: a point another sweep
            # stored after this one started (its claim released on storing) is not computed
            # twice. A point re-searched on purpose (retry_infeasible) is skipped only if it
            # became feasible meanwhile; a retry after a new neighbour is always computed.
            row = self.store.get(pt.model, pt.speed, pt.stride_frequency, formulation=self.form)
            if row is not None and (pt not in self.stored_at_start or row.feasible):
                self.store.release(pt.model, pt.speed, pt.stride_frequency, self.form, self.owner)
                fr.running.discard(p)
                fr.done[p] = bool(row.feasible) or fr.done.get(p, False)
                self.report.skipped.append(pt)
                if self.bar is not None:
                    self.bar.update(1)
                return self.next(workers)
        return pt

    def keep_claims(self) -> None:
        """Renew this sweep's claims every 30 s."""
        if time.perf_counter() - self._renewed > 30.0:
            self.store.renew(self.owner)
            self._renewed = time.perf_counter()

    def revisit(self) -> bool:
        """Look again at the points other sweeps were computing: stored meanwhile -> done (with
        their stored outcome); claim expired -> pending again. Returns whether any remain."""
        for pt in list(self.deferred):
            p = (pt.speed, pt.stride_frequency)
            fr = self.frontiers[pt.model]
            row = self.store.get(pt.model, pt.speed, pt.stride_frequency, formulation=self.form)
            if row is not None:
                self.deferred.discard(pt)
                fr.done[p] = bool(row.feasible) or fr.done.get(p, False)
                self.report.skipped.append(pt)
            elif self.store.claim(pt.model, pt.speed, pt.stride_frequency, self.form, self.owner):
                self.deferred.discard(pt)
                self.store.release(pt.model, pt.speed, pt.stride_frequency, self.form, self.owner)
                fr.pending.append(p)
        return bool(self.deferred)

    def args(self, pt: SweepPoint) -> tuple:
        seeds, feasible = _neighbour_seed(self.store, pt, self.form, self.frontiers[pt.model].radius)
        self.seeded[pt] = feasible
        # a retried point searches with other annealer seeds than its earlier attempts
        retry = self.frontiers[pt.model].retries.get((pt.speed, pt.stride_frequency), 0)
        policy = self.policy
        if retry:
            policy = replace(policy, rng=policy.rng + retry * len(policy.budgets))
        return (pt.model, pt.speed, pt.stride_frequency, policy.budgets[0], policy.rng, seeds,
                self.optimise_torques, False, self.form, policy)

    def record(self, pt: SweepPoint, rows: list[dict]) -> None:
        self.store.put_point(rows, replace="better")
        self.store.release(pt.model, pt.speed, pt.stride_frequency, self.form, self.owner)
        final = rows[-1]
        self.report.done.append({"model": pt.model, "speed": pt.speed, "stride_frequency": pt.stride_frequency,
                                 "feasible": bool(final["feasible"]), "cost_of_transport": final["cost_of_transport"],
                                 "wall_time": final["wall_time"], "restarts": final["restarts"],
                                 "seed_origin": final["seed_origin"]})
        again = self.frontiers[pt.model].finish((pt.speed, pt.stride_frequency), bool(final["feasible"]),
                                                self.policy.max_retries, self.seeded.pop(pt, ()))
        self.report.retried += [SweepPoint(pt.model, q[0], q[1]) for q in again]
        if self.bar is not None:
            self.bar.total = self.total + len(self.report.retried)
            self.bar.update(1)

    def failed(self, pt: SweepPoint, exc: BaseException) -> None:
        self.store.release(pt.model, pt.speed, pt.stride_frequency, self.form, self.owner)
        self.report.failed.append((pt, f"{type(exc).__name__}: {exc}"))
        self.frontiers[pt.model].running.discard((pt.speed, pt.stride_frequency))

    def waiting(self) -> bool:
        """Nothing to start here: wait (bounded by the time limit) for the points other sweeps on
        the store are computing; True while some remain."""
        if not self.deferred or time.perf_counter() > self.deadline:
            return False
        if not self.revisit():
            return False
        time.sleep(2.0)
        self.keep_claims()
        return True

    def local(self, workers: int, pool=None) -> None:
        if pool is None:  # here, one point at a time (a thread renews the claims meanwhile)
            import threading

            stop = threading.Event()

            def renew():
                with ResultStore(self.store.path) as own:
                    while not stop.wait(30.0):
                        own.renew(self.owner)

            keeper = threading.Thread(target=renew, daemon=True)
            keeper.start()
            try:
                while True:
                    pt = self.next(1)
                    if pt is None:
                        if self.more():
                            continue
                        return
                    try:
                        rows = run_point(*self.args(pt))
                    except Exception as exc:  # a point that crashes is reported, the sweep goes on
                        self.failed(pt, exc)
                        continue
                    self.record(pt, rows)
            finally:
                stop.set()
        self.drive(workers, lambda pt: pool.submit(run_point, *self.args(pt)),
                   lambda futs: wait(futs, timeout=30.0, return_when=FIRST_COMPLETED)[0])

    def more(self) -> bool:
        """Whether to go on once nothing is running: points other sweeps compute are still to be
        waited for, or points came back to pending, within the time limit."""
        return self.waiting() or (any(f.pending for f in self.frontiers.values())
                                  and time.perf_counter() <= self.deadline)

    def drive(self, workers: int, submit, wait_some) -> None:
        """Keep ``workers`` points running (``submit(point) -> future``), store each as it
        finishes (``wait_some(futures) -> the finished ones``, at most ~30 s per call)."""
        running = {}
        while True:
            while len(running) < workers and (pt := self.next(workers)) is not None:
                running[submit(pt)] = pt
            if not running:
                if self.more():
                    continue
                return
            finished = wait_some(list(running))
            self.keep_claims()
            for fut in finished:
                pt = running.pop(fut)
                try:
                    rows = fut.result()
                except Exception as exc:  # a point that crashes is reported, the sweep goes on
                    self.failed(pt, exc)
                    continue
                self.record(pt, rows)

    def dask(self, scheduler: str) -> None:
        try:
            from distributed import Client
            from distributed import wait as dwait
        except ImportError as exc:  # pragma: no cover - depends on the installation
            raise PinospineError("scheduler: Dask distributed is not installed (pip install 'pinospine[cluster]')"
                                 ) from exc
        try:
            client = Client(scheduler, timeout=30)
        except OSError as exc:
            raise PinospineError(f"scheduler: cannot reach the Dask scheduler at {scheduler!r}: {exc}") from exc
        try:
            nworkers = max(1, len(client.scheduler_info().get("workers", {})))

            def wait_some(futs):
                try:
                    return dwait(futs, timeout=30.0, return_when="FIRST_COMPLETED").done
                except TimeoutError:
                    return set()

            self.drive(nworkers, lambda pt: client.submit(run_point, *self.args(pt), retries=3, pure=False,
                                                          key=f"pinospine-point-{uuid.uuid4().hex}"), wait_some)
        finally:
            client.close()


def schedule(points: list[SweepPoint], workers: int) -> list[SweepPoint]:
    """The order a sweep submits ``points`` in (nearest-first, as :func:`grid` gives them) on
    ``workers`` workers: unchanged for one worker; else the last ``2 * workers`` points
    longest stride period first (ties: the given order)."""
    if workers <= 1 or len(points) <= 1:
        return list(points)
    cut = max(0, len(points) - 2 * workers)
    tail = sorted(points[cut:], key=lambda p: -1.0 / p.stride_frequency)  # stable: ties keep their order
    return list(points[:cut]) + tail


def _start_method() -> str:
    """``fork`` on Linux from a single-threaded process (workers inherit the imported package),
    else ``spawn`` (threads, or platforms where forking is unsafe)."""
    import sys
    import threading

    if sys.platform.startswith("linux") and threading.active_count() == 1:
        return "fork"
    return "spawn"


def _orphan_guard() -> None:
    """Worker initializer: on Linux, ask the kernel to end this worker when its parent (the
    coordinating process) dies, even by ``kill -9`` (``prctl(PR_SET_PDEATHSIG, SIGTERM)``), and
    end it at once if the parent is already gone. Elsewhere a no-op (the pool's own
    broken-pipe detection remains)."""
    import signal
    import sys

    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except OSError:  # pragma: no cover - no libc.so.6
        return
    if os.getppid() == 1:  # the parent died before the request took effect
        os._exit(1)


def _ready() -> int:
    return os.getpid()


def _start_pool(workers: int) -> ProcessPoolExecutor:
    """A process pool whose ``workers`` processes are running (one trivial task each)."""
    import multiprocessing as mp

    pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context(_start_method()),
                               initializer=_orphan_guard)
    try:
        for fut in [pool.submit(_ready) for _ in range(workers)]:
            fut.result()
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    return pool
