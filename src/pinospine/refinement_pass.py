"""A refinement pass over a results store: every stored point's gait refined locally
(:func:`pinospine.refine_gait`), optionally also from its neighbours' gaits, the better outcome
replacing the stored one (docs/search.md, "Local refinement").

A point refined by a pass carries ``+refine`` in its budget label (``standard+refine``), its
attempts list the refinement (``{"budget": "refine", "start": "own" | "neighbour@SPEED,SF",
...}``) and its evaluations include the refinement's. A pass is resumable: a point already
refined is skipped unless ``again``; each point is stored as soon as it is done, so a pass that
is killed loses only the points in progress.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from .continuation import neighbour_radius, neighbour_seeds
from .decision import decision_size, timed_candidates
from .errors import PinospineError
from .formulation import formulation as make_formulation
from .refinement import BUDGET, refine_gait
from .store import STAGES, ResultStore, point_row

REFINED = "+refine"  # the budget label's suffix of a refined point


def _torques(x: np.ndarray, reference: np.ndarray, base: int) -> np.ndarray:
    return x if len(x) == base + 2 else np.concatenate([x[:base], reference[-2:]])


# The attempt entry that separates a stored point's attempts under another formulation (the source
# variant's, carried over by a pass ``from_formulation``) from those under its own
FORMULATION_MARK = "formulation"


def _mark(form) -> dict:
    return {"budget": FORMULATION_MARK, "formulation": form.key()}


def _refined_from(row: dict) -> set[str]:
    """The starts (``"own"``, ``"neighbour@SPEED,SF"``) a pass already refined a stored row from
    under the row's own formulation: the attempts after the last :data:`FORMULATION_MARK` entry.
    A row computed from another variant's gaits (``seed_origin="variant"``) stored before the mark
    existed has none that can be told apart from the source's: none counts."""
    attempts = json.loads(row["attempts"]) if row.get("attempts") else []
    marks = [i for i, a in enumerate(attempts) if a.get("budget") == FORMULATION_MARK]
    if marks:
        attempts = attempts[marks[-1] + 1:]
    elif row.get("seed_origin") == "variant":
        attempts = []
    return {a["start"] for a in attempts if a.get("budget") == "refine" and "start" in a}


def refine_point(model: str, speed: float, stride_frequency: float, starts: list[tuple[str, list, tuple | None]],
                 formulation, budget: int = BUDGET, document: str | None = None) -> dict:
    """Refine one point from each start ``(origin, decision, found_at)`` (runs in a worker
    process): ``{"origin", "gait", "evaluations", "attempts", "start"}`` — the best refined
    gait (feasible first, then the lowest cost of transport; None when no start gave a feasible
    one) and the first start as evaluated under ``formulation``. ``document``: the point's stored
    gait (JSON text), whose phase velocities are the fixed-point warm starts of every evaluation
    of the refinement from the ``"own"`` start (:func:`pinospine.gait.document_table`; the table
    then grows with that refinement's own fixed points): evaluated fresh, a stored gait's fixed
    points can be missed by Newton's method from its straight-line guess, and the start then looks
    incomplete. A neighbour's start has a fresh table."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from .fixed_point_table import FixedPointTable
    from .gait import document_table
    from .models import load_model, model_for

    m = load_model(model)
    form = make_formulation(formulation)
    base = decision_size(m, timing=form.timing)
    best, attempts, evaluations, first = None, [], 0, None
    own = np.asarray(starts[0][1], dtype=float) if starts else None
    for origin, x, at in starts:
        x = np.asarray(x, dtype=float)
        cands = [x] if at is None else timed_candidates(m, speed, stride_frequency, x, form.timing, at=at)
        for c in cands:
            c = _torques(np.asarray(c, dtype=float), own if own is not None and len(own) == base + 2 else x, base)
            if len(c) != base + 2:
                continue
            t0 = time.perf_counter()
            table = (document_table(document, model_for(m, form)) if origin == "own" and document is not None
                     else FixedPointTable(None))
            ref = refine_gait(m, speed, stride_frequency, c, formulation=form, budget=budget, table=table)
            evaluations += ref.evaluations
            first = first or ref.start
            g = ref.gait
            attempts.append({"budget": "refine", "start": origin, "evaluations": ref.evaluations,
                             "iterations": ref.iterations, "status": ref.status, "feasible": g.feasible,
                             "cost_of_transport": g.cost_of_transport, "violation_measure": g.violation_measure,
                             "cost_of_transport_before": ref.start.cost_of_transport,
                             "feasible_before": ref.start.feasible,
                             "wall_time": time.perf_counter() - t0})
            if g.feasible and (best is None or g.cost_of_transport < best[1].cost_of_transport):
                best = (origin, g)
    return {"origin": best[0] if best else None, "gait": best[1] if best else None, "evaluations": evaluations,
            "attempts": attempts, "start": first}


def _coarse_first(jobs):
    """The sort key of :func:`refine_store`'s jobs ``(model, (speed, sf), ...)``: ``(level, speed,
    sf, model)``, level 0 for every other speed and stride frequency of the model's points."""
    speeds, freqs = {}, {}
    for model, (v, f), *_ in jobs:
        speeds.setdefault(model, set()).add(v)
        freqs.setdefault(model, set()).add(f)
    rank = {m: ({v: i for i, v in enumerate(sorted(speeds[m]))}, {f: i for i, f in enumerate(sorted(freqs[m]))})
            for m in speeds}

    def key(job):
        model, (v, f) = job[0], job[1]
        sv, sf = rank[model]
        return (0 if sv[v] % 2 == 0 and sf[f] % 2 == 0 else 1, v, f, model)
    return key


def refine_store(db: str | Path, *, formulation=None, models=("rigid", "articulated"), budget: int = BUDGET,
                 neighbours: bool = False, again: bool = False, workers: int | None = None,
                 time_limit: float | None = None, progress: bool = True, from_formulation=None,
                 retry_infeasible: bool = False) -> dict:
    """Refine the stored points of ``formulation`` in ``db`` (see the module docstring).

    Parameters
    ----------
    db : path
        The results store (must exist).
    formulation : Formulation, dict or None
        Which variant's points (default: the package default).
    models : iterable of str
    budget : int
        Evaluations per refinement start.
    neighbours : bool
        Also start from the stored gait of every feasible neighbour (the surrounding points of
        the stored grid, on its own spacing: :func:`pinospine.continuation.neighbour_radius`,
        as the sweep's continuation takes them) that costs less than the
        point's own (any feasible neighbour when the point is infeasible; timing carried over
        as the sweep's continuation does), each neighbour once (a neighbour the point's attempts
        show it was refined from under this formulation is not tried again); with ``again``, a refined point without
        such a neighbour left is skipped.
    again : bool
        Refine points already refined (a second pass, e.g. with ``neighbours`` after the first).
    workers : int, optional
        Worker processes (default: every core).
    time_limit : float, optional
        s: no point starts after this.
    from_formulation : Formulation, dict or None
        Start from the gaits stored under this other formulation (same decision layout) and
        store the refined ones under ``formulation``: a variant computed from another's gaits
        without annealing again. A point already stored under ``formulation`` is skipped unless
        ``again`` (or ``retry_infeasible`` and it is stored infeasible); one whose refinement finds
        no feasible gait is stored as its start evaluated under ``formulation``.
    retry_infeasible : bool
        With ``from_formulation``: refine again, from the other formulation's gait, each point
        stored infeasible under ``formulation``.

    Returns
    -------
    dict
        ``refined`` (points stored better), ``tried``, ``skipped``, ``pending``, ``wall_time``, and
        ``failed`` (one line per point whose refinement raised) when any did.
    """
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    db = Path(db)
    if not db.exists():
        raise PinospineError(f"db: {str(db)!r} does not exist (a refinement pass refines stored points)")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise PinospineError(f"workers must be a positive integer, got {workers!r}")
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise PinospineError(f"budget must be a positive integer number of evaluations, got {budget!r}")
    form = make_formulation(formulation)
    source = None if from_formulation is None else make_formulation(from_formulation)
    if retry_infeasible and source is None:
        raise PinospineError("retry_infeasible refines points again from another formulation's gaits: give "
                             "from_formulation (a pass within one formulation refines every stored point anyway)")
    if source is not None and source.timing != form.timing:
        raise PinospineError("from_formulation must have the same timing as formulation (the same decision layout)")
    t0 = time.perf_counter()
    jobs, skipped = [], 0
    with ResultStore(db, readonly=True) as store:
        for model in models:
            done_here = set() if source is None else set(store.finished(model, formulation=form))
            if source is not None and retry_infeasible:
                done_here -= {(r["speed"], r["stride_frequency"]) for r in store.points(model, formulation=form)
                              if r["stage"] == STAGES[-1] and not r["feasible"]}
            rows = [r for r in store.points(model, with_gait=True, formulation=source or form)]
            finals = {(r["speed"], r["stride_frequency"]): r for r in rows if r["stage"] == STAGES[-1]}
            firsts = {(r["speed"], r["stride_frequency"]): r for r in rows if r["stage"] == STAGES[0]}
            decided = {p: {"feasible": bool(r["feasible"]), "complete": bool(r["complete"]),
                           "decision": json.loads(r["gait"])["decision"]} for p, r in finals.items()}
            # a point's surrounding points on the stored grid's own spacing (every other speed and
            # stride frequency: twice as far in grid steps), as the sweep's continuation takes them
            radius = neighbour_radius(finals)
            for p, r in finals.items():
                if not r["complete"]:
                    skipped += 1
                    continue
                if (source is None and REFINED in str(r["budget"]) or p in done_here) and not again:
                    skipped += 1
                    continue
                starts = [("own", decided[p]["decision"], None)]
                if neighbours:
                    # a feasible neighbour whose gait costs less than this point's (any, when this
                    # point is infeasible) may lie in a cheaper basin: refine from it too -- once:
                    # a neighbour this point was already refined from (its attempts say so) is not
                    # tried again, so that a killed neighbour pass resumes where it stopped
                    tried = _refined_from(r)
                    for origin, x in neighbour_seeds(decided, p, radius):
                        at = tuple(float(v) for v in origin.split("@", 1)[1].split(","))
                        if origin not in tried and decided[at]["feasible"] and (
                                not r["feasible"] or finals[at]["cost_of_transport"] < r["cost_of_transport"]):
                            starts.append((origin, x, at))
                    if len(starts) == 1 and REFINED in str(r["budget"]):
                        skipped += 1  # refined already, and no cheaper neighbour to start from
                        continue
                jobs.append((model, p, starts, r, firsts.get(p)))
    # a coarse grid first (every other speed and stride frequency of each model's stored points),
    # both models interleaved by speed and stride frequency, then the rest: a pass stopped by its
    # time limit leaves both backs covered evenly over the grid rather than one back done
    jobs.sort(key=_coarse_first(jobs))
    out = {"refined": 0, "tried": 0, "skipped": skipped, "pending": 0}
    nworkers = min(workers or os.cpu_count() or 1, max(len(jobs), 1))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), desc="refine", unit="point", leave=False)
    with ProcessPoolExecutor(max_workers=nworkers) as pool, ResultStore(db) as store:
        running = {}
        while jobs or running:
            while jobs and len(running) < nworkers and (time_limit is None or time.perf_counter() - t0 < time_limit):
                model, p, starts, final, first = jobs.pop(0)
                fut = pool.submit(refine_point, model, p[0], p[1], starts, form, budget, final.get("gait"))
                running[fut] = (model, p, final, first)
            if not running:
                break
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for fut in done:
                model, p, final, first = running.pop(fut)
                try:
                    res = fut.result()
                except Exception as exc:  # a point that crashes is reported, the pass goes on
                    out.setdefault("failed", []).append(f"{model} {p[0]:g} m/s {p[1]:g}/s: {type(exc).__name__}: {exc}")
                    if bar is not None:
                        bar.update(1)
                    continue
                out["tried"] += 1
                if bar is not None:
                    bar.update(1)
                _store(store, final, first, res, form, source)
                if source is not None or (res["gait"] is not None and (
                        not final["feasible"] or res["gait"].cost_of_transport < final["cost_of_transport"])):
                    out["refined"] += 1  # (from another formulation: every point is stored anew)
    if bar is not None:
        bar.close()
    out["pending"] = len(jobs)
    out["wall_time"] = time.perf_counter() - t0
    return out


def _store(store: ResultStore, final: dict, first: dict | None, res: dict, form, source=None) -> None:
    """Store a refined point: its stored selection row and the refined final row (replacing the
    stored final row when better), or, when the refinement found nothing better, the stored final
    row relabelled as refined (so that the pass does not repeat it) with its attempts added.
    From another formulation's gaits (``source``): the start and the refined gait (or the start
    again) as the point's two rows under ``form``."""
    old_attempts = json.loads(final["attempts"]) if final.get("attempts") else []
    # from another formulation's gaits (or a row made so before the mark existed): the source's
    # attempts, then the mark, then this formulation's (_refined_from reads only those after it)
    unmarked = final.get("seed_origin") == "variant" and not any(
        a.get("budget") == FORMULATION_MARK for a in old_attempts)
    attempts = old_attempts + ([_mark(form)] if source is not None or unmarked else []) + res["attempts"]
    label = str(final["budget"]) if REFINED in str(final["budget"]) else f"{final['budget']}{REFINED}"
    evaluations = int(final["evaluations"] or 0) + res["evaluations"]
    g = res["gait"]
    if source is not None:
        start = res["start"]
        best = g if g is not None and (not start.feasible or g.cost_of_transport < start.cost_of_transport) else start
        common = dict(budget=label, rng=final["rng"], seed_origin="variant", evaluations=evaluations,
                      wall_time=sum(a["wall_time"] for a in res["attempts"]), restarts=0, seed_point=None,
                      attempts=attempts)
        store.put_point([point_row(start, STAGES[0], **common), point_row(best, STAGES[-1], **common)],
                        replace="always")
        return
    better = g is not None and (not final["feasible"] or g.cost_of_transport < final["cost_of_transport"])
    if better:
        seed_point = res["origin"].split("@", 1)[1] if res["origin"].startswith("neighbour@") else final["seed_point"]
        row = point_row(g, STAGES[-1], budget=label, rng=final["rng"], seed_origin=final["seed_origin"],
                        evaluations=evaluations, wall_time=float(final["wall_time"] or 0.0)
                        + sum(a["wall_time"] for a in res["attempts"]), restarts=final["restarts"] or 0,
                        seed_point=seed_point, attempts=attempts)
    else:
        row = {k: v for k, v in final.items() if k != "id"}
        row.update(budget=label, evaluations=evaluations, attempts=json.dumps(attempts))
    rows = ([{k: v for k, v in first.items() if k != "id"}] if first is not None else []) + [row]
    # replaced whatever the outcome (a relabelled row is the stored one with its attempts added)
    store.put_point(rows, replace="always")


__all__ = ["REFINED", "refine_point", "refine_store"]
