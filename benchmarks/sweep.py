"""Family ``sweep``: sweep throughput with 1 and 2 local workers.

A tiny grid (rigid, 7.5 m/s, two stride frequencies in ``--quick``, eight otherwise; budget 4 /
300) is swept by ``ps.sweep(..., workers=1)`` and ``workers=2``, each in a fresh subprocess with
a fresh results store in a temporary folder (a rerun on the same store would skip finished
points); points per minute are reported with the ratio ``2 workers / 1 worker``. A worker count
whose child fails or times out makes the family one ``skipped`` row with the reason.

Run as a child: ``python -m benchmarks.sweep --workers N --points K --budget B --db PATH``
prints ``{"points": K, "wall_s": ...}``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pinospine as ps

from .common import REPO, Row, Settings, skipped

GRID_SFS = (1.5, 1.4, 1.6, 1.3, 1.7, 1.2, 1.8, 1.1)
SPEED = 7.5


def child(workers: int, n_points: int, budget: int, db: str) -> dict:
    kw = {"models": ["rigid"], "speeds": [SPEED], "stride_frequencies": list(GRID_SFS[:n_points]), "budget": budget,
          "db": db, "workers": workers, "rng": 0, "progress": False,
          "refine": False}  # the annealing's throughput (the refinement has its own benchmark rows)
    t0 = time.perf_counter()
    report = ps.sweep(**kw)
    wall = time.perf_counter() - t0
    points = len(report.done)
    if points == 0:
        return {"error": f"no point finished ({len(report.failed)} failed: {report.failed[:1]})"}
    return {"points": points, "failed": len(report.failed), "wall_s": wall,
            "kwargs": {k: str(v) for k, v in kw.items()}}


def run(settings: Settings, log=print) -> list[Row]:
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
            cmd = [sys.executable, "-m", "benchmarks.sweep", "--workers", str(workers), "--points",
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
