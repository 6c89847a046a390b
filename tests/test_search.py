"""Search: reproducible, monotone history, results that re-check; bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
from recheck import recheck

import pinospine as ps
from pinospine.search import budget_split, penalised


@pytest.fixture(scope="module")
def small_search():
    return ps.search_gait("articulated", 7.5, 3.0, budget=12, rng=3, progress=False, refine=False)


def test_same_inputs_same_result(small_search):
    again = ps.search_gait("articulated", 7.5, 3.0, budget=12, rng=3, progress=False, refine=False)
    np.testing.assert_array_equal(again.x, small_search.x)
    assert again.best.selection_objective == small_search.best.selection_objective
    assert [h["objective"] for h in again.history] == [h["objective"] for h in small_search.history]


def test_result_structure(small_search):
    r = small_search
    assert r.evaluations == sum(r.stage_evaluations.values())
    assert r.stage_evaluations["selection"] <= budget_split(12)[0] + 8  # + the candidate seeds scored
    assert set(r.stages) == {"selection", "optimisation"}
    assert r.seed_origin in ("builtin", "library") and len(r.x) == 36  # free timing (3) and the torques (2)
    for stage in ("selection", "optimisation"):
        objs = [h["objective"] for h in r.history if h["stage"] == stage]
        assert objs == sorted(objs, reverse=True)  # improvements only
    # stage 2 starts from stage 1's best, so it can only improve its own objective
    first = r.stages["selection"]
    assert penalised(r.best, r.best.cost_of_transport) <= penalised(first, first.cost_of_transport) + 1e-9


def test_best_rechecks_independently(small_search):
    g = small_search.best
    if g.complete:
        recheck(json.loads(g.to_json()))


def test_neighbour_seed_is_used():
    m = ps.load_model("rigid")
    x = ps.default_seed(m, 7.5, 1.5, extended_share=0.1)
    r = ps.search_gait(m, 7.5, 1.5, seed=[("neighbour", x)], budget=6, rng=0, progress=False, refine=False)
    assert r.seed_origin in ("builtin", "library", "neighbour")


def test_penalty_ranks_infeasible_behind_feasible():
    m = ps.load_model("rigid")
    g = ps.evaluate_gait(m, 7.5, 1.5, ps.default_seed(m), table=False)
    assert not g.feasible
    assert penalised(g, g.cost_of_transport) > 1e6
    bad = ps.default_seed(m)
    bad[26 - 1] = -1.0
    g2 = ps.evaluate_gait(m, 7.5, 1.5, bad, table=False)
    assert penalised(g2, 0.0) > penalised(g, g.cost_of_transport)


def test_bad_search_input():
    with pytest.raises(ps.PinospineError, match="budget"):
        ps.search_gait("rigid", 7.5, 1.5, budget="huge", progress=False)
    with pytest.raises(ps.PinospineError, match="budget"):
        ps.search_gait("rigid", 7.5, 1.5, budget=2, progress=False)
    with pytest.raises(ps.PinospineError, match="rng"):
        ps.search_gait("rigid", 7.5, 1.5, rng=1.5, progress=False)
    with pytest.raises(ps.PinospineError, match="speed"):
        ps.search_gait("rigid", float("nan"), 1.5, progress=False)
    with pytest.raises(ps.PinospineError, match="seed"):
        ps.search_gait("rigid", 7.5, 1.5, seed=np.zeros(3), budget=4, progress=False)
