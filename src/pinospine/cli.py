"""The ``pinospine`` command: a thin layer over the Python API.

``pinospine demo`` (the README's main job), ``info``, ``search``, ``sweep``, ``show``,
``export``, ``import``, ``bench``. Bad arguments exit with status 2 and one line on stderr; nothing stored
is touched.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
from pathlib import Path

from .errors import PinospineError

DEFAULT_DB = "results.sqlite"


def _finite(text: str, name: str, positive: bool = True) -> float:
    try:
        v = float(text)
    except ValueError as exc:
        raise PinospineError(f"--{name} must be a number, got {text!r}") from exc
    if not math.isfinite(v) or (positive and v <= 0):
        raise PinospineError(f"--{name} must be a positive finite number, got {text!r}")
    return v


def _writable_folder(folder: Path, path: str, flag: str) -> None:
    """Check, writing nothing, that ``folder`` exists or can be created: its nearest existing
    ancestor is a writable folder (the missing ones are created when the output is written)."""
    import os

    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise PinospineError(f"{flag}: cannot create the folder of {path!r}: {str(existing)!r} is a file, "
                             "expected a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise PinospineError(f"{flag}: {path!r} is not writable")


def _output_file(path: str | None, flag: str) -> Path | None:
    """Check an output file's path before any work, writing nothing: not a directory, in a
    folder that exists or can be created (it is created when the file is written), writable.
    Returns the path (None when not given)."""
    import os

    if path is None:
        return None
    p = Path(path)
    if p.is_dir():
        raise PinospineError(f"{flag}: {path!r} is a directory; expected a file path")
    _writable_folder(p.parent, path, flag)
    if p.exists() and not os.access(p, os.W_OK):
        raise PinospineError(f"{flag}: {path!r} is not writable")
    return p


def _output_dir(path: str, flag: str) -> Path:
    """Check an output folder's path before any work, writing nothing: a folder, or one that
    can be created."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise PinospineError(f"{flag}: {path!r} is a file; expected a folder")
    _writable_folder(p, path, flag)
    return p


def _budget(text, flag: str = "--budget"):
    """A budget name or evaluation count, checked before any work (None stays None)."""
    from pinospine.search import BUDGETS, budget_split

    if text is None:
        return None
    value = int(text) if text.strip().isdigit() else text.strip()
    try:
        budget_split(value)
    except PinospineError as exc:
        raise PinospineError(f"{flag} must be one of {', '.join(BUDGETS)} or an integer >= 4 (evaluations), "
                             f"got {text!r}") from exc
    return value


def _seed(value: int, flag: str = "--rng") -> int:
    if value < 0:
        raise PinospineError(f"{flag} must be a non-negative integer seed, got {value!r}")
    return value


def _workers(value: int | None, flag: str = "--workers") -> int | None:
    if value is not None and value < 1:
        raise PinospineError(f"{flag} must be a positive integer (worker processes), got {value!r}")
    return value


def _scheduler(text: str | None) -> str | None:
    """A Dask scheduler's address, ``[PROTOCOL://]HOST:PORT`` (checked before the store is opened)."""
    import re

    if text is not None and not re.fullmatch(r"(?:[a-z][a-z0-9+.-]*://)?(?:\[[0-9a-fA-F:.]+\]|[^:/\s]+):\d{1,5}",
                                             text.strip()):
        raise PinospineError(f"--scheduler must be a Dask scheduler address tcp://HOST:PORT, got {text!r}")
    return text


def _fmt(v, spec=".3f"):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, spec) if isinstance(v, float) else str(v)


def _table(rows: list[list[str]], header: list[str]) -> str:
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows, strict=True)]
    lines = ["  ".join(str(h).rjust(w) for h, w in zip(header, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(str(c).rjust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    return "\n".join(lines)


def _add_formulation(p: argparse.ArgumentParser) -> None:
    """The modelling-choice flags (docs/formulation.md, "Formulation options")."""
    g = p.add_argument_group("formulation (the modelling choices; defaults: free timing, physical torque "
                             "mapping, joint limits, no force limit)")
    g.add_argument("--timing", choices=["free", "mean_speed"], help="phase timing (default: free)")
    g.add_argument("--torque-mapping", choices=["physical", "dissertation"],
                   help="how hip torques act; 'dissertation' is Appendix B's NON-PHYSICAL mapping (default: physical)")
    g.add_argument("--no-joint-limits", action="store_true", help="no anatomical joint ranges")
    g.add_argument("--force-limit", metavar="N_S", help="enforce |foot impulse| <= N_S N*s (e.g. 50, §3.1.8.1)")
    g.add_argument("--cost", choices=["kinetic_energy", "actuator_work"],
                   help="what the CoT measures: eq. 3.11's kinetic-energy changes or every actuator's absolute "
                        "work (default: kinetic_energy)")


def _formulation(args):
    from pinospine.formulation import formulation

    fl = _finite(args.force_limit, "force-limit") if args.force_limit is not None else ...
    return formulation(None, timing=args.timing, torque_mapping=args.torque_mapping,
                       joint_limits=False if args.no_joint_limits else None, force_limit=fl, cost=args.cost)


# ----------------------------------------------------------------------------- commands
def cmd_info(args) -> int:
    import numpy as np

    import pinospine as ps

    for m in [ps.load_model(name) for name in args.model]:  # every model loaded (checked) before any output
        print(f"{m!r}  coordinates {', '.join(m.coordinates)}  joints {', '.join(m.joints)}")
        rows = [[b, _fmt(p["mass"], "g"), _fmt(p["inertia"], "g"), _fmt(p["com_offset"], "g")]
                for b, p in m.parameters().items()]
        print(_table(rows, ["body", "mass kg", "I kg*m^2", "COM offset m"]))
        q = np.zeros(m.n)
        q[1] = 0.6
        qd = np.zeros(m.n)
        qd[0] = 7.5
        qdd = m.flight_acceleration(q, qd)
        com_acc = (m.com(q + 1e-4 * qd + 0.5e-8 * qdd) - 2 * m.com(q) + m.com(q - 1e-4 * qd + 0.5e-8 * qdd)) / 1e-8
        q_st = q.copy()
        q_st[1] -= m.feet(q)["rear"][1]
        _, force = m.stance_acceleration(q_st, np.zeros(m.n), "rear")
        print("dynamics sanity (legs straight down, torso level, x' = 7.5 m/s):")
        print(_table([
            ["flight COM acceleration z (m/s^2)", _fmt(float(com_acc[1]), ".4f"), "-9.81 (free fall)"],
            ["total mass (kg)", _fmt(m.total_mass, ".4f"), "24"],
            ["rear stance at rest: ground force Fz (N)", _fmt(float(force[1]), ".3f"),
             "< 24 g = 235.44 (the free front leg falls)"],
            ["potential energy at z = 0.6 (J)", _fmt(m.potential_energy(q), ".3f"), "M g z_com"],
            ["kinetic energy at 7.5 m/s (J)", _fmt(m.kinetic_energy(q, qd), ".3f"), "0.5 M v^2 = 675"],
        ], ["check", "value", "expected"]))
        print()
    return 0


def cmd_models(args) -> int:
    """``models list`` / ``models derive ROBOT [--spine] [-o NAME.urdf]`` (docs/robots.md)."""
    from pinospine import robots
    from pinospine.sweep import reference

    if args.action == "list":
        if args.robot is not None:
            raise PinospineError(f"robot: `models list` takes no robot (that is `models derive ROBOT`), got "
                                 f"{args.robot!r}")
        for flag, given in (("--spine", args.spine), ("--out", args.out is not None)):
            if given:
                raise PinospineError(f"{flag} is an option of `models derive`, not of `models list`")
        have = robots.available()
        rows = []
        for name, (_, title) in robots.ROBOTS.items():
            if have[name] is None:
                rows.append([name, title, "-", "-", "-", "-", "-", "not shipped by the installed example-robot-data"])
                continue
            d = robots.derivation(name)
            v, sf = reference(name)
            rows.append([name, title, _fmt(d.total_mass, ".2f"), _fmt(d.legs["rear"].upper_length, ".3f"),
                         _fmt(d.legs["rear"].lower_length, ".3f"), _fmt(2 * d.half_length, ".3f"),
                         _fmt(d.froude_scale, ".3f"),
                         f"{v:g} m/s at {sf:g} /s (rigid), {reference(name + robots.SPINE_SUFFIX)[1]:g} /s (spine)"])
        print(_table(rows, ["robot", "", "mass kg", "thigh m", "shank m", "hip-hip m", "Froude scale",
                            "reference point"]))
        print("models: ROBOT (rigid back) and ROBOT_spine (spine joint), e.g. `pinospine sweep --model solo12`; "
              "write one with `pinospine models derive ROBOT [--spine] -o NAME.urdf`")
        return 0
    if args.robot is None:
        raise PinospineError("robot: `models derive` needs a robot (one of `pinospine models list`)")
    if args.robot not in robots.ROBOTS:
        raise PinospineError(f"robot must be one of {', '.join(robots.ROBOTS)}; got {args.robot!r}")
    out = _output_file(args.out, "--out")
    if out is not None and out.suffix.lower() != ".urdf":
        raise PinospineError(f"--out must name a .urdf file (NAME.urdf), got {args.out!r}")
    m, path = robots.derive_model(args.robot, spine=args.spine, path=out)
    v, sf = reference(m.name)
    print(f"wrote {path}: {m!r} from {m.source}")
    rows = [[b, _fmt(p["mass"], ".4g"), _fmt(p["inertia"], ".4g"), _fmt(p["com_offset"], ".4g")]
            for b, p in m.parameters().items()]
    print(_table(rows, ["body", "mass kg", "I kg*m^2", "COM offset m"]))
    print(f"Froude scale {robots.froude_scale(m):.4f}: reference point {v:g} m/s at {sf:g} strides/s; load it with "
          f"ps.load_model({str(path)!r}) or by its name {m.name!r}")
    return 0


def _summary_rows(results):
    rows = []
    for name, speed, sf, g in results:
        tq = g.metrics.get("max_impulsive_torque") or {}
        rows.append([name, _fmt(speed, "g"), _fmt(sf, "g"), _fmt(g.cost_of_transport, ".4f"),
                     _fmt(g.metrics.get("max_impulse_force_magnitude"), ".2f"),
                     f"{_fmt(tq.get('value'), '.2f')} ({tq.get('joint', '-')}@{tq.get('where', '-')})",
                     "yes" if g.feasible else f"no ({len(g.violations)})"])
    return _table(rows, ["model", "speed", "SF", "CoT", "max |I_F| N*s", "max impulsive torque N*m*s", "feasible"])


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


def _open_store(path):
    from pinospine.store import ResultStore

    return ResultStore(path, readonly=True)


def cmd_show(args) -> int:
    with _open_store(args.db) as store:
        rows = store.points()
    if args.json:
        print("pinospine: warning: show --json is deprecated; use --format json (--json names a file elsewhere)",
              file=sys.stderr)
    if args.json or args.format == "json":
        import datetime

        for r in rows:
            for k in ("feasible", "complete", "physical"):
                if r.get(k) is not None:
                    r[k] = bool(r[k])
            if r.get("created") is not None:
                r["created"] = datetime.datetime.fromtimestamp(r["created"], datetime.UTC).isoformat()
            for k in ("attempts", "formulation"):
                if isinstance(r.get(k), str):
                    r[k] = json.loads(r[k])
        print(json.dumps(rows, indent=1))
        return 0
    from pinospine.formulation import formulation

    table = [[r["model"], _fmt(r["speed"], "g"), _fmt(r["stride_frequency"], "g"), r["stage"],
              _fmt(r["cost_of_transport"], ".4f"), "yes" if r["feasible"] else "no",
              _fmt(r["violation_measure"], ".3g"), _fmt(r["max_impulse_force"], ".2f"), str(r["evaluations"]),
              _fmt(r["wall_time"], ".1f"), formulation(r["formulation"]).label()] for r in rows]
    print(_table(table, ["model", "speed m/s", "SF 1/s", "stage", "CoT", "feasible", "violation",
                         "max |I_F| N*s", "evals", "wall s", "formulation"]) if table else "no stored points")
    return 0


def cmd_export(args) -> int:
    _output_file(args.out, "--out")
    if args.format == "jsonl.gz":
        if not args.out:
            raise PinospineError("--out: a file is needed for --format jsonl.gz")
        with _open_store(args.db) as store:
            Path(args.out).parent.mkdir(parents=True, exist_ok=True)
            n = store.export_rows(args.out)
        print(f"{n} rows -> {args.out}")
        return 0
    with _open_store(args.db) as store:
        rows = store.points(with_gait=args.format == "json")
    bad = 0
    if args.format == "json":
        good = []
        for r in rows:
            try:
                r["gait"] = json.loads(r["gait"])
                r["versions"] = json.loads(r["versions"]) if r.get("versions") else None
            except (TypeError, json.JSONDecodeError) as exc:  # one damaged row: said, the others exported
                bad += 1
                print(f"pinospine: error: {args.db}: row {r.get('id')} ({r.get('model')} {r.get('speed')} m/s "
                      f"{r.get('stride_frequency')}/s {r.get('stage')}) has a damaged gait document ({exc}); "
                      "skipped", file=sys.stderr)
                continue
            good.append(r)
        rows = good
        text = json.dumps(rows, indent=1)
    else:
        buf = io.StringIO()
        if rows:
            w = csv.DictWriter(buf, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        text = buf.getvalue()
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text)
    else:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
    return 1 if bad else 0


def cmd_import(args) -> int:
    from pinospine.store import ResultStore, read_export

    _output_file(args.db, "--db")
    points = read_export(args.file, "file")  # the whole file checked before the database is opened
    with ResultStore(args.db) as store:
        n = store.import_points(points)
    print(f"{n} rows written to {args.db}")
    return 0


def cmd_study(args) -> int:
    from pinospine import study

    for name in args.variant:  # every name checked before the first variant's work starts
        study.variant(name)
    _finite(str(args.minutes), "minutes")
    _workers(args.workers)
    for flag, dest, action in (("--retry-infeasible", "retry_infeasible", "run"), ("--neighbours", "neighbours",
                               "refine"), ("--again", "again", "refine"), ("--refine", "refine", "convergence")):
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
                                  refine=args.refine)
            print(f"{name}: {n} searches")
        return 0
    if args.action == "outputs":
        for name in args.variant:
            print(f"{name}: {study.write_outputs(name)} points")
        return 0
    from pinospine.study_report import write_report

    print(f"wrote {write_report()}")
    return 0


def cmd_report(args) -> int:
    import pinospine as ps
    from pinospine.report import check_output_dir

    check_output_dir(args.out, create=False, name="-o/--out")  # before any work
    path = ps.report(args.db, args.out, progress=not args.quiet)
    print(f"wrote {path} (figures in {path.parent / 'figures'}, playback pages in {path.parent / 'playback'})")
    return 0


def cmd_play(args) -> int:
    """A gait played in the browser: live from a loopback server until interrupted, or --html."""
    import signal
    import time

    import pinospine as ps
    from pinospine.live_playback import DEFAULT_HOST, LivePlayback, open_in_browser
    from pinospine.playback import gait_page, playable

    slow = _finite(args.slow, "slow")
    fps = _finite(args.fps, "fps") if args.fps is not None else None
    if args.strides < 1:
        raise PinospineError(f"--strides must be a positive integer, got {args.strides!r}")
    if args.port is not None and not 0 <= args.port <= 65535:
        raise PinospineError(f"--port must be an integer from 0 to 65535, got {args.port!r}")
    if args.host is not None and not args.host.strip():
        raise PinospineError("--host must be an address to listen on (e.g. 127.0.0.1), got ''")
    html_path = _output_file(args.html, "--html")
    point = {"--model": args.model, "--speed": args.speed, "--stride-frequency": args.stride_frequency}
    flags = [f for f, v in (("--timing", args.timing), ("--torque-mapping", args.torque_mapping), ("--cost", args.cost),
                            ("--no-joint-limits", args.no_joint_limits), ("--force-limit", args.force_limit)) if v]
    if args.db is None:
        if args.gait is None:
            raise PinospineError("gait: expected a gait JSON file, or --db with --model, --speed and "
                                 "--stride-frequency")
        given = [f for f, v in point.items() if v is not None] + flags
        if given:
            raise PinospineError(f"{given[0]}: selects a stored point, only with --db (a gait file is played as it is)")
    else:
        if args.gait is not None:
            raise PinospineError(f"gait: either a gait file ({args.gait!r}) or --db, not both")
        missing = [f for f, v in point.items() if v is None]
        if missing:
            raise PinospineError(f"{missing[0]}: required with --db (the stored point to play: --model, --speed, "
                                 "--stride-frequency)")
        speed, sf = _finite(args.speed, "speed"), _finite(args.stride_frequency, "stride-frequency")
        form = _formulation(args)

    def gait_file(path: str, flag: str):
        p = Path(path)
        if p.is_dir():
            raise PinospineError(f"{flag}: {path!r} is a directory; expected a gait JSON file")
        if not p.is_file():
            raise PinospineError(f"{flag}: no gait file at {path!r}")
        try:
            return ps.load_gait(p)
        except PinospineError as exc:
            raise PinospineError(f"{flag}: {str(exc).removeprefix('source: ')}") from None

    def stored(store, model: str, flag: str):
        row = store.get(model, speed, sf, formulation=form)
        if row is None:
            raise PinospineError(f"{flag}: no stored {model} gait at {speed:g} m/s, {sf:g} strides/s "
                                 f"({form.label()}) in {args.db!r}")
        try:
            return row.gait_document
        except (TypeError, json.JSONDecodeError) as exc:
            raise PinospineError(f"{flag}: the stored {model} gait is damaged ({exc})") from None

    other = args.compare
    by_model = (args.db is not None and other is not None and not other.lower().endswith(".json")
                and "/" not in other and not Path(other).exists())  # a model's stored point, not a file
    if args.db is None:
        gaits = [gait_file(args.gait, "gait")]
    else:
        with _open_store(args.db) as store:
            gaits = [stored(store, args.model, "db")]
            if by_model:
                gaits.append(stored(store, args.compare, "--compare"))
    if args.compare is not None and not by_model:
        gaits.append(gait_file(args.compare, "--compare"))
    docs = [playable(g) for g in gaits]  # the work starts here (a stored gait is re-evaluated)
    if html_path is not None:
        html_path.parent.mkdir(parents=True, exist_ok=True)
        gait_page(docs[0], html_path, fps=fps or 60.0, strides=args.strides, follow=not args.travel,
                  compare=docs[1] if len(docs) > 1 else None, slow=slow)
        print(f"wrote {html_path}")
        return 0
    host = args.host or DEFAULT_HOST
    pb = LivePlayback(docs, slow=slow, strides=args.strides, follow=not args.travel, fps=fps or 30.0, host=host,
                      port=args.port)
    what = " vs ".join(f"{d['model']} {d['speed']:g} m/s {d['stride_frequency']:g}/s" for d in docs)
    print(f"playing {what} at {pb.url} (Ctrl-C to stop)", flush=True)
    if host not in ("127.0.0.1", "localhost", "::1"):
        print(f"pinospine: warning: listening on {host}: the playback is reachable from other machines",
              file=sys.stderr)
    if not args.no_browser and not open_in_browser(pb.url):
        print("pinospine: no desktop browser to open: open the URL yourself", file=sys.stderr)

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    previous = {s: signal.signal(s, h) for s, h in ((signal.SIGTERM, interrupt),  # Ctrl-C even when started in
                                                    (signal.SIGINT, signal.default_int_handler))}  # the background
    try:
        while pb.running:
            time.sleep(0.25)
    except KeyboardInterrupt:
        pass
    finally:
        pb.stop()
        for s, h in previous.items():
            signal.signal(s, h)
    print("pinospine: playback stopped", file=sys.stderr)
    return 0


def cmd_demo(args) -> int:
    import pinospine as ps
    from pinospine.store import ResultStore, search_rows
    from pinospine.sweep import REFERENCE

    if "--out" in sys.argv[1:] and "--out-dir" not in sys.argv[1:]:
        print("pinospine: warning: demo --out is deprecated; use --out-dir (--out names a file elsewhere)",
              file=sys.stderr)
    budget = _budget(args.budget)
    rng = _seed(args.rng)
    out = _output_dir(args.out_dir, "--out-dir")
    _output_file(args.db, "--db")
    db = args.db or str(out / DEFAULT_DB)
    results = []
    with ResultStore(db) as store:
        out.mkdir(parents=True, exist_ok=True)
        for name in ("rigid", "articulated"):
            speed, sf = REFERENCE[name]
            if not args.quiet:
                print(f"searching {name} at {speed} m/s, {sf} strides/s (budget {args.budget}) ...", file=sys.stderr)
            r = ps.search_gait(name, speed, sf, budget=budget, rng=rng, progress=not args.quiet)
            store.put_point(search_rows(r, budget=args.budget, rng=rng))
            r.best.to_json(out / f"{name}_gait.json")
            if r.best.complete:
                from .plots import save_gait_figures

                save_gait_figures(r.best, out, prefix=f"{name}_")
                from .playback import gait_page

                gait_page(r.best, out / f"{name}_playback.html")
            results.append((name, speed, sf, r.best))
    print(_summary_rows(results))
    sfs = {sf for _, _, sf, _ in results}
    if len(sfs) > 1 or str(args.budget) == "quick":
        print(f"note: the rows are each model's reference point ({', '.join(f'{sf:g}' for sf in sorted(sfs))} "
              f"strides/s) at the {args.budget} budget: not a comparison of the backs (docs/study.md is)")
    page = ps.report(db, out / "report", progress=not args.quiet)
    print(f"stored in {db}; gaits in {out}/rigid_gait.json and {out}/articulated_gait.json; figures "
          f"{out}/<model>_{{ground_forces,energy,work_shares,stick_figures}}.png; browser playback "
          f"{out}/<model>_playback.html; the analysis report of the store: {page}")
    for name, _, _, g in results:
        for v in g.violations[:6]:
            print(f"  {name}: {v.name} at {v.where}: {v.value:.4g} (bound {v.bound:.4g})")
    return 0


def cmd_bench(args) -> int:
    json_path = _output_file(args.json, "--json")  # before the suite runs (minutes), not after
    if (Path.cwd() / "benchmarks" / "__main__.py").is_file() and str(Path.cwd()) not in sys.path:
        sys.path.insert(0, str(Path.cwd()))  # a console script's sys.path does not hold the checkout
    try:
        from benchmarks.__main__ import main as bench_main
    except ImportError as exc:
        raise PinospineError("bench: the benchmark suite lives in the source tree; run `pinospine bench` or "
                             "`python -m benchmarks` from the root of a checkout") from exc
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
    argv = (["--quick"] if args.quick else []) + (["--json", args.json] if args.json else [])
    return int(bench_main(argv) or 0)


# ----------------------------------------------------------------------------- parser
def _sub(sub, name: str, text: str) -> argparse.ArgumentParser:
    """A subcommand whose one-line help is also its description."""
    return sub.add_parser(name, help=text, description=text)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pinospine", description="Planar rigid and articulated bounding quadrupeds on "
                                "Pinocchio: gait search, sweeps, results.")
    p.add_argument("--version", action="version", version=_version())
    sub = p.add_subparsers(dest="command", required=True)

    d = _sub(sub, "demo", "quick search at the reference point of each model (the README's main job)")
    d.add_argument("--out-dir", default="pinospine-demo", help="output folder (default: %(default)s)")
    d.add_argument("--out", dest="out_dir", help=argparse.SUPPRESS)  # deprecated alias of --out-dir
    d.add_argument("--db", help="results database (default: OUT/results.sqlite)")
    d.add_argument("--budget", default="quick", help="quick|standard|paper|N evaluations (default: %(default)s)")
    d.add_argument("--rng", type=int, default=0, help="random seed (default: %(default)s)")
    d.add_argument("--quiet", action="store_true", help="no progress bars")
    d.set_defaults(func=cmd_demo)

    i = _sub(sub, "info", "model parameters and a dynamics sanity table")
    i.add_argument("--model", nargs="+", default=["rigid", "articulated"], help="models or URDF paths")
    i.set_defaults(func=cmd_info)

    s = _sub(sub, "search", "search a gait at one speed and stride frequency")
    s.add_argument("--model", default="rigid", choices=["rigid", "articulated"], help="the back (default: %(default)s)")
    s.add_argument("--speed", required=True, help="m/s")
    s.add_argument("--stride-frequency", required=True, help="strides per second")
    s.add_argument("--budget", default="quick", help="quick|standard|paper|N evaluations (default: %(default)s)")
    s.add_argument("--rng", type=int, default=0, help="seed of the annealer (default: %(default)s)")
    s.add_argument("--fixed-torques", action="store_true", help="keep the stance torques at their seed values")
    s.add_argument("--constructive", action="store_true", help="also build a seed stance-first (1-3 minutes)")
    s.add_argument("--refine", action="store_true",
                   help="end with the local refinement (SLSQP on the CoT under every constraint)")
    s.add_argument("--json", help="write the best gait's JSON here")
    _add_formulation(s)
    s.add_argument("--db", help="also store the point in this results database")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=cmd_search)

    w = _sub(sub, "sweep", "speed x stride-frequency sweep into a results database")
    w.add_argument("--model", default="both", choices=["rigid", "articulated", "both"],
                   help="which backs (default: %(default)s)")
    w.add_argument("--speeds", help="start:stop:step or a comma list (default: the preset's)")
    w.add_argument("--stride-frequencies", help="start:stop:step or a comma list (default: the preset's)")
    w.add_argument("--preset", default="quick", choices=["quick", "standard", "paper"],
                   help="grid and budget ladder (default: %(default)s; standard and paper: the dissertation's grid)")
    w.add_argument("--budget", help="one search per point at quick|standard|paper|N (default: the preset's ladder)")
    w.add_argument("--budgets", help="escalating per-point budget ladder, e.g. quick,standard,9000")
    w.add_argument("--max-retries", type=int, help="re-searches of an infeasible point once a neighbour is feasible")
    w.add_argument("--yes", action="store_true", help="run a grid of more than 1000 points")
    w.add_argument("--retry-infeasible", action="store_true",
                   help="search the stored infeasible points of the grid again instead of skipping them")
    w.add_argument("--refine", action="store_true",
                   help="end every point's search with the local refinement (budget labels +refine)")
    w.add_argument("--db", default=DEFAULT_DB, help="results database (default: %(default)s)")
    w.add_argument("--workers", type=int, help="local worker processes (default: every core)")
    w.add_argument("--scheduler", help="tcp://HOST:PORT of a Dask distributed scheduler")
    w.add_argument("--rng", type=int, default=0,
                   help="annealer seed of every point's first search (default: %(default)s)")
    w.add_argument("--constructive", nargs="?", const="yes", default="auto",
                   choices=["yes", "fallback", "never", "auto"],
                   help="build seeds stance-first: yes (every point), fallback (the last rung of a point with no "
                        "feasible neighbour; the standard/paper presets' default), never")
    _add_formulation(w)
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    w.set_defaults(func=cmd_sweep)

    mo = _sub(sub, "models", "planar virtual-leg models derived from the quadrupeds of example-robot-data "
              "(docs/robots.md)")
    mo.add_argument("action", choices=["list", "derive"],
                    help="list: the derivable robots and their parameters; derive: write one robot's URDF")
    mo.add_argument("robot", nargs="?", help="derive: the robot (a name `models list` shows)")
    mo.add_argument("--spine", action="store_true",
                    help="derive: the spine-jointed model (torso split at its midpoint)")
    mo.add_argument("-o", "--out", metavar="NAME.urdf",
                    help="derive: the URDF to write (default: the user cache, ~/.cache/pinospine/robots)")
    mo.set_defaults(func=cmd_models)
    from .robots import model_names

    for action in (*s._actions, *w._actions):  # search and sweep --model also take the derived models' names
        if action.dest == "model":
            action.choices = [*action.choices, *model_names()]

    sh = _sub(sub, "show", "the stored points as a table (or JSON)")
    sh.add_argument("--db", default=DEFAULT_DB, help="results database (default: %(default)s)")
    sh.add_argument("--format", choices=["table", "json"], default="table",
                    help="a table with units, or a JSON list with one object per stored row (default: %(default)s)")
    sh.add_argument("--json", action="store_true", help=argparse.SUPPRESS)  # deprecated: --format json
    sh.set_defaults(func=cmd_show)

    e = _sub(sub, "export", "export the stored points")
    e.add_argument("--db", default=DEFAULT_DB, help="results database (default: %(default)s)")
    e.add_argument("--format", choices=["json", "csv", "jsonl.gz"], default="json",
                   help="json / csv (summary rows), or jsonl.gz: every row with its gait, for `pinospine import`")
    e.add_argument("--out", help="file to write (default: stdout)")
    e.set_defaults(func=cmd_export)

    im = _sub(sub, "import", "store the rows of a `pinospine export --format jsonl.gz` file")
    im.add_argument("file", help="the .jsonl.gz export")
    im.add_argument("--db", default=DEFAULT_DB, help="results database (default: %(default)s)")
    im.set_defaults(func=cmd_import)

    st = _sub(sub, "study", "the rigid-versus-spine study under each formulation variant (docs/study.md)")
    st.add_argument("action", choices=["run", "refine", "convergence", "outputs", "report"],
                    help="run: compute (or continue) variants for --minutes and write their docs/study files; "
                         "refine: refine every stored gait locally (SLSQP) and rewrite those files; "
                         "convergence: best CoT against budget and rng at six points per model; "
                         "outputs: rewrite those files from the databases; report: write docs/study.md")
    st.add_argument("variant", nargs="*", default=["default"], help="variant names (pinospine.study.VARIANTS)")
    st.add_argument("--minutes", type=float, default=60.0, help="no point starts after this (default: %(default)s)")
    st.add_argument("--workers", type=int, help="local worker processes (default: every core)")
    st.add_argument("--preset", default="standard", choices=["quick", "standard", "paper"],
                    help="budget ladder (default: %(default)s)")
    st.add_argument("--retry-infeasible", action="store_true",
                    help="run: search the stored infeasible points again (e.g. with --preset paper)")
    st.add_argument("--neighbours", action="store_true",
                    help="refine: also start from each feasible neighbour's stored gait")
    st.add_argument("--again", action="store_true", help="refine: also the points a pass already refined")
    st.add_argument("--refine", action="store_true",
                    help="convergence: end every search with the local refinement")
    st.add_argument("--quiet", action="store_true", help="no progress bar")
    st.set_defaults(func=cmd_study)

    rp = _sub(sub, "report", "the analysis report of a results database: PNG figures and one self-contained HTML page "
              "(docs/report.md)")
    rp.add_argument("--db", default=DEFAULT_DB, help="results database to report on (default: %(default)s)")
    rp.add_argument("-o", "--out", required=True, metavar="DIR",
                    help="output folder: index.html, figures/ and playback/ are written there")
    rp.add_argument("--quiet", action="store_true", help="no progress bar")
    rp.set_defaults(func=cmd_report)

    pl = _sub(sub, "play", "play a gait in the browser: a live meshcat viewer on 127.0.0.1, or one static page "
              "(docs/playback.md)")
    pl.add_argument("gait", nargs="?", metavar="GAIT", help="gait JSON file (or select a stored point with --db)")
    pl.add_argument("--db", help="results database to take the gait from (with --model, --speed, --stride-frequency)")
    pl.add_argument("--model", help="with --db: the model (rigid, articulated or a derived model's name)")
    pl.add_argument("--speed", help="with --db: m/s")
    pl.add_argument("--stride-frequency", help="with --db: strides per second")
    _add_formulation(pl)
    pl.add_argument("--compare", metavar="OTHER",
                    help="play another gait beside it, aligned by stride fraction: a gait JSON file, or with --db a "
                         "model name (its stored point at the same speed, stride frequency and formulation)")
    pl.add_argument("--slow", default="1", help="play this many times slower than real time (default: %(default)s)")
    pl.add_argument("--strides", type=int, default=3, help="strides in sequence before the loop (default: %(default)s)")
    pl.add_argument("--travel", action="store_true",
                    help="the body runs through a wide, still view (default: a treadmill, the camera on the body)")
    pl.add_argument("--fps", help="frames per second (default: 30 live, 60 keyframes in --html)")
    pl.add_argument("--html", metavar="FILE", help="write the self-contained static page here instead (no server)")
    pl.add_argument("--no-browser", action="store_true", help="serve and print the URL only")
    pl.add_argument("--host", help="address to listen on (default: 127.0.0.1, this machine only)")
    pl.add_argument("--port", type=int, help="port (default: the first free one from 7000; 0: any free one)")
    pl.set_defaults(func=cmd_play)

    b = _sub(sub, "bench", "the benchmark suite (from a source checkout)")
    b.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run, not figures to quote)")
    b.add_argument("--json", help="write every row as JSON here")
    b.set_defaults(func=cmd_bench)
    return p


def _version() -> str:
    from . import __version__

    return f"pinospine {__version__}"


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except PinospineError as exc:
        print(f"pinospine: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pinospine: interrupted (finished points are stored)", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
