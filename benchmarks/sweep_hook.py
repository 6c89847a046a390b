"""Family ``sweep``: sweep throughput with 1 and 2 local workers.

Hook: if ``pinospine.sweep`` exists and has a callable ``sweep``, a tiny grid (one model,
one speed, two stride frequencies in ``--quick``, eight otherwise; budget 4 / 300) is
swept with ``workers=1`` and ``workers=2``, each in a fresh subprocess with a fresh results
store in a temporary folder (a rerun on the same store would skip finished points), and
points per minute are reported with the ratio ``2 workers / 1 worker``. The call's keyword
arguments are taken from ``sweep``'s signature (``model``/``models``, ``speeds``,
``stride_frequencies``, ``budget``, ``workers``, ``db``/``store``/``path``, ``progress``/
``quiet``, ``rng``); a required parameter outside that list makes the row ``skipped`` with
the signature in the reason. Otherwise: ``skipped: <reason>``.

Run as a child: ``python -m benchmarks.sweep_hook --workers N --points K --budget B --db PATH``
prints ``{"points": K, "wall_s": ...}``.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import inspect
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .common import REPO, Row, Settings, skipped

GRID_SFS = (1.5, 1.4, 1.6, 1.3, 1.7, 1.2, 1.8, 1.1)
SPEED = 7.5


def _find_sweep():
    """``(callable, "")`` or ``(None, reason)``."""
    try:
        spec = importlib.util.find_spec("pinospine.sweep")
    except (ImportError, ValueError) as exc:
        return None, f"pinospine.sweep cannot be located ({exc})"
    if spec is None:
        return None, "pinospine.sweep does not exist yet"
    try:
        mod = importlib.import_module("pinospine.sweep")
    except Exception as exc:
        return None, f"importing pinospine.sweep failed: {type(exc).__name__}: {exc}"
    fn = getattr(mod, "sweep", None)
    if not callable(fn):
        return None, "pinospine.sweep has no callable `sweep`"
    return fn, ""


def _kwargs(fn, workers: int, n_points: int, budget: int, db: str) -> tuple[dict | None, str]:
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError) as exc:
        return None, f"cannot read the signature of sweep ({exc})"
    sfs = list(GRID_SFS[:n_points])
    offer = {"model": "rigid", "models": ["rigid"], "speeds": [SPEED], "stride_frequencies": sfs,
             "budget": budget, "workers": workers, "n_workers": workers, "db": db, "store": db, "path": db,
             "database": db, "progress": False, "quiet": True, "rng": 0}
    kw = {}
    for name, par in sig.parameters.items():
        if par.kind in (par.VAR_POSITIONAL, par.VAR_KEYWORD):
            continue
        if name in offer:
            kw[name] = offer[name]
        elif par.default is par.empty:
            return None, f"sweep{sig} needs {name!r}, which the hook does not know how to fill"
    if not any(k in kw for k in ("workers", "n_workers")):
        return None, f"sweep{sig} has no `workers` parameter"
    return kw, ""


def child(workers: int, n_points: int, budget: int, db: str) -> dict:
    fn, reason = _find_sweep()
    if fn is None:
        return {"error": reason}
    kw, reason = _kwargs(fn, workers, n_points, budget, db)
    if kw is None:
        return {"error": reason}
    t0 = time.perf_counter()
    report = fn(**kw)
    wall = time.perf_counter() - t0
    done = getattr(report, "done", None)
    failed = getattr(report, "failed", None) or []
    points = len(done) if done is not None else n_points
    if points == 0:
        return {"error": f"no point finished ({len(failed)} failed: {failed[:1]})"}
    return {"points": points, "failed": len(failed), "wall_s": wall, "kwargs": {k: str(v) for k, v in kw.items()}}


def run(settings: Settings, log=print) -> list[Row]:
    fn, reason = _find_sweep()
    if fn is not None:
        kw, reason = _kwargs(fn, 1, 2, 10, "x.sqlite")
        if kw is None:
            fn = None
    if fn is None:
        log(f"  sweep: skipped: {reason}")
        return [skipped("sweep", "throughput", reason)]
    n_points = 2 if settings.quick else 8
    # a throughput row needs enough points, each long enough (~5 s), that neither the pool's
    # start-up (~1 s: spawn + import) nor the imbalance of the last points (their costs differ
    # by 2x at the same budget: 4 points on 2 workers measured 1.6x for that reason) dominates
    budget = 4 if settings.quick else 300
    timeout = 40 if settings.quick else 600
    results = {}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory(prefix="pinospine-sweep-") as tmp:
            db = str(Path(tmp) / "results.sqlite")
            cmd = [sys.executable, "-m", "benchmarks.sweep_hook", "--workers", str(workers), "--points",
                   str(n_points), "--budget", str(budget), "--db", db]
            try:
                out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=str(REPO),
                                     env={**os.environ, "PINOSPINE_CACHE": tmp})
                res = json.loads(out.stdout.strip().splitlines()[-1]) if out.stdout.strip() else \
                    {"error": f"exit {out.returncode}: {(out.stderr or '').strip().splitlines()[-1:]}"}
            except subprocess.TimeoutExpired:
                res = {"error": f"timed out after {timeout} s"}
            except (OSError, ValueError) as exc:
                res = {"error": f"{type(exc).__name__}: {exc}"}
        if "error" in res:
            log(f"  sweep: skipped: {res['error']}")
            return [skipped("sweep", "throughput", f"workers={workers}: {res['error']}")]
        results[workers] = res
    rows = []
    ppm = {w: 60.0 * r["points"] / r["wall_s"] for w, r in results.items()}
    for w, r in results.items():
        note = f"{r['points']} points, budget {budget}, seconds per point"
        if settings.quick:
            note += "; quick: so small a grid mostly measures start-up (worker spawn, imports), not throughput"
        rows.append(Row("sweep", f"workers={w}", model="rigid", seconds=r["wall_s"] / r["points"],
                        ratio=ppm[w] / ppm[1], ratio_desc="points/min vs 1 worker", notes=note,
                        extra={"points_per_minute": ppm[w], "points": r["points"], "wall_s": r["wall_s"],
                               "kwargs": r.get("kwargs")}))
        log(f"  sweep workers={w}: {ppm[w]:.2f} points/min")
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, required=True)
    ap.add_argument("--points", type=int, required=True)
    ap.add_argument("--budget", type=int, required=True)
    ap.add_argument("--db", required=True)
    a = ap.parse_args(argv)
    print(json.dumps(child(a.workers, a.points, a.budget, a.db)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
