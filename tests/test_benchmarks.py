"""Smoke test of the benchmark suite: ``python -m benchmarks --quick --json`` runs and writes every row.

No timing thresholds: timings never decide a test. The suite's figures are in
docs/performance.md.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
FAMILIES = ("api", "hotpath", "baseline", "floor", "search", "sweep", "native")
API_CALLS = {"mass_matrix", "flight_acceleration", "stance_acceleration", "feet", "com", "kinetic_energy",
             "transition_impulses", "touchdown"}
PHASE_ROWS = {"shoot_sens", "shoot", "flow", "phase_derivatives", "simulate_phase", "fp_cold", "fp_warm"}
GAIT_ROWS = {"gait_fps_cold", "gait_fps_warm", "evaluate_gait_warm", "evaluate_gait_warm_search", "evaluate_gait_cold"}
PHASES = {"flight", "front_stance", "rear_stance"}
MODELS = {"rigid", "articulated"}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "quick.json"
    proc = subprocess.run([sys.executable, "-m", "benchmarks", "--quick", "--json", str(out)], cwd=str(REPO),
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return json.loads(out.read_text()), proc.stdout


def _finite(x) -> bool:
    return isinstance(x, int | float) and math.isfinite(x)


def test_every_family_and_machine(report):
    doc, stdout = report
    assert doc["schema"] == "pinospine.benchmarks/1" and doc["quick"] is True
    for key in ("cpu_model", "cores", "python", "pin", "numpy"):
        assert doc["machine"][key], key
    families = {r["family"] for r in doc["rows"]}
    assert set(FAMILIES) <= families, set(FAMILIES) - families
    assert not [r for r in doc["rows"] if r["status"] == "error"]
    for title in ("== 1.", "== 2.", "== 3.", "== 4.", "== 5b."):
        assert title in stdout


def test_rows_have_finite_timings(report):
    doc, _ = report
    for r in doc["rows"]:
        for key in ("family", "name", "model", "phase", "kernel", "median", "unit", "ratio", "notes", "status"):
            assert key in r, (key, r)
        if r["status"] == "ok" and r["family"] != "native":
            assert _finite(r["median"]) and r["median"] >= 0, r
            assert _finite(r["median_s"]) and r["unit"] in ("us", "ms", "s"), r
        elif r["status"] == "skipped":
            assert r["notes"].startswith("skipped: ") and len(r["notes"]) > len("skipped: "), r


def test_api_rows_cover_every_call(report):
    doc, _ = report
    api = [r for r in doc["rows"] if r["family"] == "api" and r["status"] == "ok"]
    for model in MODELS:
        names = {r["name"] for r in api if r["model"] == model}
        assert names == API_CALLS, (model, API_CALLS ^ names)
    for r in api:
        assert _finite(r["raw_s"]) and _finite(r["ratio"]) and r["ratio"] > 0, r
        assert _finite(r["mapped_s"]) and _finite(r["ratio_mapped"]) and r["ratio_mapped"] > 0, r


def test_hotpath_rows_per_phase_model_kernel(report):
    doc, _ = report
    kernels = doc["kernels"]
    hot = [r for r in doc["rows"] if r["family"] == "hotpath" and r["status"] == "ok"]
    for model in MODELS:
        assert "python" in kernels[model]["available"]
        for kernel in kernels[model]["available"]:
            rows = [r for r in hot if r["model"] == model and r["kernel"] == kernel]
            have = {(r["name"], r["phase"]) for r in rows}
            for name in PHASE_ROWS:
                for phase in PHASES:
                    assert (name, phase) in have, (model, kernel, name, phase)
            for name in GAIT_ROWS:
                assert (name, None) in have, (model, kernel, name)
            for r in rows:
                assert r["steps"] > 0 and r["kernel_calls"] > 0, r
                assert r["in_compiled"] is None or 0.0 <= r["in_compiled"] <= 1.0, r
                if r["name"].startswith(("fp_", "gait_fps")):
                    assert r["converged"], r
    for model, info in kernels.items():
        for kernel in info["unavailable"]:  # an unavailable kernel is a visible skipped row
            assert any(r["family"] == "hotpath" and r["status"] == "skipped" and r["kernel"] == kernel
                       and r["model"] == model for r in doc["rows"])


def test_baseline_has_ratios_and_residuals(report):
    doc, _ = report
    base = [r for r in doc["rows"] if r["family"] == "baseline" and r["status"] == "ok"]
    for model in MODELS:
        names = {(r["name"], r["phase"]) for r in base if r["model"] == model}
        for phase in PHASES:
            assert {("fp_cold", phase), ("fp_warm", phase), ("simulate_phase", phase)} <= names
        assert ("gait_fps_cold", None) in names
    for r in base:
        assert _finite(r["ratio"]) and r["ratio"] > 0, r
        if r["name"] != "simulate_phase":
            assert _finite(r["residual"]), r


def test_hooks_report_rows_or_reasons(report):
    doc, _ = report
    for family in ("floor", "search", "sweep", "native"):
        rows = [r for r in doc["rows"] if r["family"] == family]
        assert rows, family
        for r in rows:
            assert r["status"] in ("ok", "skipped"), r


def test_search_rows_report_the_compiled_share(report):
    doc, _ = report
    rows = [r for r in doc["rows"] if r["family"] == "search" and r["status"] == "ok"]
    assert rows
    for r in rows:
        share = r["in_compiled"]
        assert share is not None and 0.0 < share <= 1.0, r
        assert r["pinocchio_calls_all"] > 0 and r["kernel_entry_calls"], r


def test_native_parsing():
    """The native family's two parsers: py-spy raw stacks to categories (loop samples only), and
    the worker's time per call (the perturbation's reference)."""
    from benchmarks import native

    raw = "\n".join([
        "main (x.py:1);_native_sample_loop (benchmarks/native.py:118);aba (libpinocchio_default.so) 3",
        "main (x.py:1);_native_sample_loop (benchmarks/native.py:118);f (pinospine/gait.py:10) 1",
        "main (x.py:1);_native_sample_loop (benchmarks/native.py:118);g (_multiarray_umath.cpython-311.so) 2",
        "main (x.py:1);import (x.py:2);aba (libpinocchio_default.so) 9",  # outside the loop: dropped
    ])
    counts, total = native.classify(raw)
    assert total == 6 and counts["pinocchio"] == 3 and counts["interpreter"] == 1 and counts["numpy"] == 2
    assert native._per_call("warm-up\n12 calls 0.001500000 s/call\n") == pytest.approx(0.0015)
    assert native._per_call("no report") is None


def test_api_ab_runs_against_a_revision():
    """``python -m benchmarks.api_ab``: this checkout's API against HEAD's, every api row once."""
    proc = subprocess.run([sys.executable, "-m", "benchmarks.api_ab", "--against", "HEAD", "--rounds", "1"],
                          cwd=str(REPO), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    rows = [line for line in proc.stdout.splitlines()[1:] if line.strip()]
    assert len(rows) == 2 * 9, proc.stdout
    for line in rows:
        assert line.split()[0] in MODELS and line.count("x ") >= 4, line


def test_gradients_ab_runs_against_a_revision_and_finds_the_same_gradients():
    """``python -m benchmarks.gradients_ab``: this checkout's stride gradients against HEAD's
    (the same code loaded twice: the same entries, differences at rounding level)."""
    proc = subprocess.run([sys.executable, "-m", "benchmarks.gradients_ab", "--against", "HEAD", "--rounds", "1"],
                          cwd=str(REPO), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    rows = [line for line in proc.stdout.splitlines()[2:] if line.startswith("| ")]
    assert sorted(r.split("|")[1].strip() for r in rows) == sorted(MODELS), proc.stdout
    for line in rows:
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert float(cells[4]) <= 1e-12 and cells[5].startswith("yes"), line
