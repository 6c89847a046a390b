"""The ``pinospine study`` command: the study's actions over its variants (docs/study.md)."""

from __future__ import annotations

import json

from .cli_arguments import _finite, _workers
from .errors import PinospineError


def cmd_study(args) -> int:
    from pinospine import study

    for name in args.variant:  # every name checked before the first variant's work starts
        study.variant(name)
    _finite(str(args.minutes), "minutes")
    _workers(args.workers)
    for flag, dest, action in (("--retry-infeasible", "retry_infeasible", "run"),
                               ("--neighbours", "neighbours", "refine"), ("--again", "again", "refine"),
                               ("--refine", "refine", "convergence"), ("--budgets", "budgets", "convergence"),
                               ("--paper-points", "paper_points", "convergence")):
        if getattr(args, dest) and args.action != action:
            raise PinospineError(f"{flag} is an option of `study {action}`, not of `study {args.action}`")
    if args.action == "outputs":
        for name in args.variant:
            if not study.paths(name)["db"].is_file():
                raise PinospineError(f"variant {name!r}: no results database at {str(study.paths(name)['db'])!r} "
                                     f"(run `pinospine study run {name}` first)")
    if args.action == "run":
        for name in args.variant:
            out = study.run_variant(name, args.minutes, workers=args.workers, preset=args.preset,
                                    progress=not args.quiet, retry_infeasible=args.retry_infeasible)
            print(json.dumps(out))
        return 0
    if args.action == "refine":
        for name in args.variant:
            out = study.refine_variant(name, args.minutes, workers=args.workers, neighbours=args.neighbours,
                                       again=args.again, progress=not args.quiet)
            print(json.dumps(out))
        return 0
    if args.action == "convergence":
        for name in args.variant:
            n = study.convergence(args.minutes, workers=args.workers, variant_name=name, progress=not args.quiet,
                                  refine=args.refine, budgets=tuple(args.budgets or study.CONVERGENCE_BUDGETS),
                                  points=study.CONVERGENCE_PAPER_POINTS if args.paper_points else None)
            print(f"{name}: {n} searches")
        return 0
    if args.action == "mechanism":
        from pinospine.study_mechanism import write_mechanism

        for name in args.variant:
            print(f"{name}: wrote {write_mechanism(name)}")
        return 0
    if args.action == "outputs":
        for name in args.variant:
            print(f"{name}: {study.write_outputs(name)} points")
        return 0
    from pinospine.study_report import write_report

    print(f"wrote {write_report()}")
    return 0
