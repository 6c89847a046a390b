"""The committed study results re-check: every stored feasible gait of each computed variant
re-evaluates (``ps.reevaluate``: from its decision vector, under its recorded formulation, the
document's phase velocities as the fixed points' starting guesses) to its stored cost of
transport and feasibility, and one per model and variant passes the independent integrator
(tests/recheck.py)."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import pytest
from recheck import recheck

import pinospine as ps

STUDY = Path(__file__).resolve().parents[1] / "docs" / "study"
EXPORTS = sorted(STUDY.glob("*.jsonl.gz"))


def _rows(path: Path, k: int = 10_000) -> list[dict]:
    """The final rows of (up to ``k``) feasible points of each model, in file order."""
    out, count = [], {}
    with gzip.open(path, "rt") as f:
        for line in f:
            r = json.loads(line)
            if r["stage"] == "optimisation" and r["feasible"] and count.get(r["model"], 0) < k:
                count[r["model"]] = count.get(r["model"], 0) + 1
                out.append(r)
    return out


@pytest.mark.skipif(not EXPORTS, reason="no study results committed yet")
@pytest.mark.parametrize("path", EXPORTS, ids=[p.name.split(".")[0] for p in EXPORTS])
def test_stored_study_gaits_reevaluate_to_their_numbers(path):
    rows = _rows(path)
    assert rows
    checked = set()
    for r in rows:
        g = ps.reevaluate(json.loads(r["gait"]))
        assert g.feasible, (r["model"], r["speed"], r["stride_frequency"], [v.to_dict() for v in g.violations])
        # (eq. 3.11's optima under the refinement drive the cost of transport to ~1e-9, the level
        # of the evaluation's own noise: there the comparison is absolute, to 1e-10)
        assert g.cost_of_transport == pytest.approx(r["cost_of_transport"], rel=1e-6, abs=1e-10)
        if r["model"] not in checked:
            recheck(json.loads(g.to_json()))
            checked.add(r["model"])
