"""Entry point: ``python -m benchmarks [--quick] [--json out.json] [--only FAMILY ...]``."""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

from . import FAMILIES, SCHEMA
from .common import Row, Settings, errored, machine_info
from .report import print_report


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks",
                                 description="pinospine benchmark suite (run from the repository root)")
    ap.add_argument("--quick", action="store_true", help="fewer repeats, no py-spy (under ~60 s on 2 cores)")
    ap.add_argument("--json", metavar="OUT", help="write every row and the machine description to OUT")
    ap.add_argument("--only", nargs="+", choices=FAMILIES, metavar="FAMILY",
                    help=f"run only these families ({', '.join(FAMILIES)}); the baseline and floor need hotpath "
                         "for their ratios")
    ap.add_argument("--verbose", "-v", action="store_true", help="print each row as it is measured")
    ap.add_argument("--cpu", type=int, default=None, metavar="N",
                    help="pin this process (and its children) to CPU N (less migration noise on a shared machine)")
    args = ap.parse_args(argv)
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})
    settings = Settings.preset(args.quick)
    families = set(args.only or FAMILIES)
    log = print if args.verbose else (lambda *a, **k: None)

    # never touch the user's persistent fixed-point table: every table here is in memory,
    # and anything falling back to the default one lands in a throw-away folder
    cache = tempfile.TemporaryDirectory(prefix="pinospine-bench-cache-")
    os.environ["PINOSPINE_CACHE"] = cache.name

    t_start = time.perf_counter()
    machine = machine_info()
    print(f"pinospine benchmarks ({'quick' if args.quick else 'full'}) on {machine['cpu_model']}, "
          f"{machine['cores']} cores, load {machine['load_average_at_start']}, Python {machine['python']}, "
          f"pin {machine['pin']}, numpy {machine['numpy']}", flush=True)

    from . import api, baseline, floor, hotpath, native, problems, search, sweep

    rows: list[Row] = []
    refs = []
    for name in ("rigid", "articulated"):
        try:
            refs.append(problems.reference(name))
        except Exception as exc:
            rows.append(errored("setup", f"reference {name}", exc, model=name))
    kernels = {ref.model.name: problems.available_kernels(ref.model) for ref in refs}
    kernel_names = {k: v[0] for k, v in kernels.items()}
    print(f"kernels: {', '.join(f'{m}: {names}' for m, (names, _) in kernels.items())}"
          + "".join(f"; {k} unavailable ({r})" for _, (_, why) in list(kernels.items())[:1] for k, r in why.items()),
          flush=True)

    def section(title, fn):
        t0 = time.perf_counter()
        print(f"[{title}] ...", flush=True)
        try:
            out = fn()
        except Exception as exc:  # a broken family must not hide the others
            out = [errored(title, "family", exc)]
        print(f"[{title}] {time.perf_counter() - t0:.1f} s", flush=True)
        return out

    ours: dict = {}
    if "api" in families:
        rows += section("api", lambda: api.run(refs, settings, log))
    if "hotpath" in families or "baseline" in families or "floor" in families:
        def hot():
            r, o = hotpath.run(refs, kernels, settings, log)
            ours.update(o)
            return r
        hot_rows = section("hotpath", hot)
        if "hotpath" in families:
            rows += hot_rows
    if "baseline" in families:
        rows += section("baseline", lambda: baseline.run(refs, ours, kernel_names, settings, log))
    if "floor" in families:
        rows += section("floor", lambda: floor.run(refs, ours, kernel_names, settings, log))
    if "search" in families:
        rows += section("search", lambda: search.run(refs, kernel_names, settings, log))
    if "sweep" in families:
        rows += section("sweep", lambda: sweep.run(settings, log))
    if "native" in families:
        rows += section("native", lambda: native.run(settings, kernel_names, log))
    wall = time.perf_counter() - t_start
    try:
        machine["load_average_at_end"] = list(os.getloadavg())
    except OSError:  # pragma: no cover
        pass

    print_report(rows, machine, settings)
    print(f"\ntotal {wall:.1f} s; load average at start {machine.get('load_average_at_start')}, at end "
          f"{machine.get('load_average_at_end')} ({machine.get('cores')} cores: other processes share them)")
    if args.json:
        doc = {"schema": SCHEMA, "command": "python -m benchmarks " + " ".join(argv if argv is not None
                                                                                else sys.argv[1:]),
               "quick": settings.quick, "settings": settings.__dict__, "machine": machine,
               "kernels": {m: {"available": names, "unavailable": why} for m, (names, why) in kernels.items()},
               "wall_s": wall, "rows": [r.to_dict() for r in rows]}
        with open(args.json, "w") as fh:
            json.dump(doc, fh, indent=1, allow_nan=False)
        print(f"wrote {len(rows)} rows to {args.json}")
    cache.cleanup()
    return 1 if any(r.status == "error" for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
