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

import math
import os
import time
import uuid
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import _checks
from .errors import PinospineError
from .models import BUILTIN_MODELS
from .store import ResultStore, key, point_row

REFERENCE = {"rigid": (7.5, 1.5), "articulated": (7.5, 3.0)}
PAPER_SPEEDS = tuple(np.round(np.arange(6.0, 9.0 + 1e-9, 0.5), 6))
PAPER_FREQUENCIES = {"rigid": tuple(np.round(np.arange(0.9, 3.0 + 1e-9, 0.3), 6)),
                     "articulated": tuple(np.round(np.arange(2.2, 4.5 + 1e-9, 0.23), 6))}
PRESETS = {
    "quick": {"speeds": (7.5,), "frequencies": {"rigid": (1.5, 2.1), "articulated": (3.0, 3.6)}, "budget": "quick"},
    "paper": {"speeds": PAPER_SPEEDS, "frequencies": PAPER_FREQUENCIES, "budget": "paper"},
}


def parse_grid(text: str, name: str) -> tuple[float, ...]:
    """``"6:9:0.5"`` (start:stop:step, inclusive) or ``"7.0,7.5"`` -> tuple of positive floats."""
    text = str(text).strip()
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3 or parts[2] <= 0 or parts[1] < parts[0]:
                raise ValueError
            values = np.arange(parts[0], parts[1] + parts[2] * 1e-6, parts[2])
        else:
            values = [float(p) for p in text.split(",") if p.strip()]
    except ValueError as exc:
        raise PinospineError(f"{name} must be 'start:stop:step' or a comma list of numbers, got {text!r}") from exc
    values = tuple(round(float(v), 6) for v in values)
    if not values or any(not math.isfinite(v) or v <= 0 for v in values):
        raise PinospineError(f"{name} must be positive finite numbers, got {text!r}")
    return values


@dataclass(frozen=True)
class SweepPoint:
    model: str
    speed: float
    stride_frequency: float


@dataclass
class SweepReport:
    """What a sweep did: ``done`` (computed now), ``skipped`` (already stored), ``failed``."""

    db: str
    done: list[dict] = field(default_factory=list)
    skipped: list[SweepPoint] = field(default_factory=list)
    failed: list[tuple[SweepPoint, str]] = field(default_factory=list)
    wall_time: float = 0.0


def grid(models, speeds=None, stride_frequencies=None, preset: str = "quick") -> list[SweepPoint]:
    """The sweep's points, per model nearest-first from its reference point."""
    if preset not in PRESETS:
        raise PinospineError(f"preset must be one of {', '.join(PRESETS)}; got {preset!r}")
    p = PRESETS[preset]
    points = []
    for mname in models:
        sp = tuple(speeds) if speeds is not None else p["speeds"]
        fr = tuple(stride_frequencies) if stride_frequencies is not None else p["frequencies"][_kind(mname)]
        ref = REFERENCE.get(_kind(mname), (7.5, 2.0))
        pts = [SweepPoint(mname, key(s), key(f)) for s in sp for f in fr]
        pts.sort(key=lambda q: (abs(q.speed - ref[0]) / 0.5) ** 2 + (abs(q.stride_frequency - ref[1]) / 0.3) ** 2)
        points += pts
    return points


def _kind(name: str) -> str:
    return name if name in BUILTIN_MODELS else "rigid"


def run_point(model: str, speed: float, stride_frequency: float, budget, rng: int, seeds: list,
              optimise_torques: bool = True, constructive: bool = False) -> list[dict]:
    """Search one point and return its store rows (runs in a worker process)."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from .search import search_gait

    t0 = time.perf_counter()
    r = search_gait(model, speed, stride_frequency, seed=seeds or None, budget=budget, rng=rng,
                    optimise_torques=optimise_torques, progress=False, constructive=constructive)
    wall = time.perf_counter() - t0
    common = dict(budget=budget, rng=rng, seed_origin=r.seed_origin, wall_time=wall)
    return [point_row(r.stages["selection"], "selection", evaluations=r.stage_evaluations["selection"], **common),
            point_row(r.stages["optimisation"], "optimisation", evaluations=r.evaluations, **common)]


def _neighbour_seed(store: ResultStore, pt: SweepPoint) -> list:
    best = None
    for s, f in store.finished(pt.model):
        d = ((s - pt.speed) / 0.5) ** 2 + ((f - pt.stride_frequency) / 0.3) ** 2
        if d > 0 and (best is None or d < best[0]):
            best = (d, s, f)
    if best is None:
        return []
    row = store.get(pt.model, best[1], best[2])
    return [("neighbour", row.gait_document["decision"])]


def sweep(models=("rigid", "articulated"), speeds=None, stride_frequencies=None, preset: str = "quick",
          budget=None, db: str | Path = "results.sqlite", workers: int | None = None, scheduler: str | None = None,
          rng: int = 0, optimise_torques: bool = True, progress: bool = True, constructive: bool = False
          ) -> SweepReport:
    """Run (or resume) a sweep and store every finished point in ``db``.

    Parameters
    ----------
    models : iterable of str
        Model names (``"rigid"``, ``"articulated"``).
    speeds, stride_frequencies : iterables of float, optional
        The grid (default: the preset's; stride frequencies per model).
    preset : {"quick", "paper"}
        quick: 2 points per model at the quick budget; paper: speeds 6-9 m/s by 0.5, stride
        frequencies 0.9-3.0 /s (rigid) and 2.2-4.5 /s (articulated), paper budget.
    budget : str or int, optional
        Overrides the preset's budget.
    db : path
        SQLite results store (created if missing).
    workers : int, optional
        Local worker processes (default: every core).
    scheduler : str, optional
        ``tcp://host:port`` of a Dask distributed scheduler: run there instead.
    rng : int
        Seed of every point's annealer.
    constructive : bool
        Also build every point's seed stance-first (:func:`pinospine.seeding.constructive_seed`;
        minutes per point).
    """
    models = tuple(models)
    for mname in models:
        _checks.choice("model", mname, BUILTIN_MODELS)
    budget = budget if budget is not None else PRESETS[_checks.choice("preset", preset, tuple(PRESETS))]["budget"]
    from .search import budget_split

    budget_split(budget)  # validate
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise PinospineError(f"workers must be a positive integer, got {workers!r}")
    points = grid(models, speeds, stride_frequencies, preset)
    store = ResultStore(db)
    report = SweepReport(str(db))
    t0 = time.perf_counter()
    todo = []
    for pt in points:
        (report.skipped if store.has(pt.model, pt.speed, pt.stride_frequency) else todo).append(pt)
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
        if scheduler:
            _run_dask(store, todo, budget, rng, (optimise_torques, constructive), scheduler, report, bar)
        else:
            _run_local(store, todo, budget, rng, (optimise_torques, constructive), nworkers, report, bar, pool)
    finally:
        if bar is not None:
            bar.close()
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
        store.close()
    report.wall_time = time.perf_counter() - t0
    return report


def _record(store, pt, rows, report, bar):
    store.put_point(rows)
    final = rows[-1]
    report.done.append({"model": pt.model, "speed": pt.speed, "stride_frequency": pt.stride_frequency,
                        "feasible": bool(final["feasible"]), "cost_of_transport": final["cost_of_transport"],
                        "wall_time": final["wall_time"]})
    if bar is not None:
        bar.update(1)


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


def _ready() -> int:
    return os.getpid()


def _start_pool(workers: int) -> ProcessPoolExecutor:
    """A process pool whose ``workers`` processes are running (one trivial task each)."""
    import multiprocessing as mp

    pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context(_start_method()))
    try:
        for fut in [pool.submit(_ready) for _ in range(workers)]:
            fut.result()
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    return pool


def _run_local(store, todo, budget, rng, optimise_torques, workers, report, bar, pool=None):
    # optimise_torques: the (optimise_torques, constructive) options passed on to run_point;
    # pool: the running process pool of `workers` processes (None: run here, one point at a time)
    if pool is None:
        for pt in todo:
            try:
                rows = run_point(pt.model, pt.speed, pt.stride_frequency, budget, rng, _neighbour_seed(store, pt),
                                 *optimise_torques)
            except Exception as exc:  # a point that crashes is reported, the sweep goes on
                report.failed.append((pt, f"{type(exc).__name__}: {exc}"))
                continue
            _record(store, pt, rows, report, bar)
        return
    queue = schedule(todo, workers)
    running = {}
    while queue or running:
        while queue and len(running) < workers:
            pt = queue.pop(0)
            fut = pool.submit(run_point, pt.model, pt.speed, pt.stride_frequency, budget, rng,
                              _neighbour_seed(store, pt), *optimise_torques)
            running[fut] = pt
        finished, _ = wait(running, return_when=FIRST_COMPLETED)
        for fut in finished:
            pt = running.pop(fut)
            try:
                rows = fut.result()
            except Exception as exc:
                report.failed.append((pt, f"{type(exc).__name__}: {exc}"))
                continue
            _record(store, pt, rows, report, bar)


def _run_dask(store, todo, budget, rng, optimise_torques, scheduler, report, bar):
    try:
        from distributed import Client, as_completed
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise PinospineError("scheduler: Dask distributed is not installed (pip install 'pinospine[cluster]')"
                             ) from exc
    try:
        client = Client(scheduler, timeout=30)
    except OSError as exc:
        raise PinospineError(f"scheduler: cannot reach the Dask scheduler at {scheduler!r}: {exc}") from exc
    try:
        nworkers = max(1, len(client.scheduler_info().get("workers", {})))
        queue = list(todo)
        futures = {}
        ac = as_completed()

        def submit(pt):
            fut = client.submit(run_point, pt.model, pt.speed, pt.stride_frequency, budget, rng,
                                _neighbour_seed(store, pt), *optimise_torques, retries=3, pure=False,
                                key=f"pinospine-point-{uuid.uuid4().hex}")
            futures[fut.key] = pt
            ac.add(fut)

        for _ in range(min(len(queue), nworkers)):
            submit(queue.pop(0))
        for fut in ac:
            pt = futures.pop(fut.key)
            try:
                rows = fut.result()
            except Exception as exc:
                report.failed.append((pt, f"{type(exc).__name__}: {exc}"))
            else:
                _record(store, pt, rows, report, bar)
            if queue:
                submit(queue.pop(0))
    finally:
        client.close()
