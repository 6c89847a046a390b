"""The search commands of ``pinospine``: ``search`` (one point) and ``sweep`` (a grid into a
results database)."""

from __future__ import annotations

import sys

from .cli_arguments import (
    _budget,
    _finite,
    _formulation,
    _output_file,
    _scheduler,
    _seed,
    _summary_rows,
    _workers,
)
from .errors import PinospineError


def cmd_search(args) -> int:
    import pinospine as ps
    from pinospine.store import ResultStore, search_rows

    speed = _finite(args.speed, "speed")
    sf = _finite(args.stride_frequency, "stride-frequency")
    budget = _budget(args.budget)
    rng = _seed(args.rng)
    form = _formulation(args)
    json_path = _output_file(args.json, "--json")
    _output_file(args.db, "--db")
    store = ResultStore(args.db) if args.db else None
    if args.constructive and not args.quiet:
        print("building a constructive seed stance first (1-3 minutes) ...", file=sys.stderr, flush=True)
    r = ps.search_gait(args.model, speed, sf, budget=budget, rng=rng,
                       optimise_torques=not args.fixed_torques, progress=not args.quiet,
                       constructive=args.constructive, formulation=form, refine=args.refine)
    if store is not None:  # the stored point first: a failing JSON write must not lose it
        label = f"{budget}{'+refine' if args.refine else ''}"
        store.put_point(search_rows(r, budget=label, rng=args.rng))
        store.close()
    if json_path is not None:
        try:
            json_path.parent.mkdir(parents=True, exist_ok=True)
            r.best.to_json(json_path)
        except OSError as exc:
            raise PinospineError(f"--json: cannot write {str(json_path)!r}: {exc.strerror or exc} (the point is "
                                 f"{'stored in ' + args.db if args.db else 'not stored'})") from exc
    print(_summary_rows([(args.model, speed, sf, r.best)]))
    print(f"{r.evaluations} evaluations in {r.wall_time:.1f} s; seed: {r.seed_origin}; formulation: {form.label()}")
    for v in r.best.violations:
        print(f"  violation: {v.name} at {v.where}: {v.value:.4g} (bound {v.bound:.4g})")
    return 0


def cmd_sweep(args) -> int:
    import pinospine as ps
    from pinospine.sweep import parse_grid

    models = ("rigid", "articulated") if args.model == "both" else (args.model,)
    speeds = parse_grid(args.speeds, "--speeds") if args.speeds else None
    freqs = parse_grid(args.stride_frequencies, "--stride-frequencies") if args.stride_frequencies else None
    budget = _budget(args.budget)
    budgets = [_budget(b, "--budgets") for b in args.budgets.split(",")] if args.budgets else None
    form = _formulation(args)
    _seed(args.rng)
    _workers(args.workers)
    if args.max_retries is not None and args.max_retries < 0:
        raise PinospineError(f"--max-retries must be a non-negative integer, got {args.max_retries!r}")
    _scheduler(args.scheduler)
    _output_file(args.db, "--db")
    constructive = args.constructive if args.constructive != "auto" else False
    if constructive == "yes":
        constructive = True
    rep = ps.sweep(models, speeds, freqs, preset=args.preset, budget=budget, db=args.db,
                   workers=args.workers, scheduler=args.scheduler, rng=args.rng, progress=not args.quiet,
                   constructive=constructive, formulation=form, budgets=budgets,
                   max_retries=args.max_retries, allow_large=args.yes, retry_infeasible=args.retry_infeasible,
                   refine=args.refine)
    feasible = sum(1 for d in rep.done if d["feasible"])
    print(f"{len(rep.done)} points computed ({feasible} feasible, {len(rep.retried)} re-searched after a "
          f"neighbour), {len(rep.skipped)} already stored, {len(rep.failed)} failed ({rep.wall_time:.1f} s) -> "
          f"{rep.db}; formulation: {rep.formulation.label()}")
    for pt, why in rep.failed:
        print(f"  failed: {pt.model} {pt.speed:g} m/s {pt.stride_frequency:g}/s: {why}")
    return 1 if rep.failed else 0
