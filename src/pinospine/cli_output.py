"""The output commands of ``pinospine``: ``report`` (the analysis report of a store), ``play``
(a gait in the browser) and ``demo`` (the README's main job)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from .cli_arguments import (
    DEFAULT_DB,
    _budget,
    _finite,
    _formulation,
    _open_store,
    _output_dir,
    _output_file,
    _seed,
    _summary_rows,
)
from .errors import PinospineError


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
                            ("--no-joint-limits", args.no_joint_limits), ("--force-limit", args.force_limit),
                            ("--min-stance", getattr(args, "min_stance", None))) if v]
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
            r = ps.search_gait(name, speed, sf, budget=budget, rng=rng, progress=not args.quiet, refine=args.refine)
            store.put_point(search_rows(r, budget=f"{args.budget}{'+refine' if args.refine else ''}", rng=rng))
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
