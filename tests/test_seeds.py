"""Shipped seeds re-evaluate from scratch to feasible, complete strides that re-check
independently; a quick search from them keeps feasibility and does not lose CoT."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest
from recheck import recheck

import pinospine as ps
from pinospine.decision import library_seeds, seed_library, with_timing
from pinospine.formulation import DEFAULT, LEGACY


@pytest.mark.parametrize("kind", ["rigid", "articulated"])
def test_library_seeds_are_feasible_from_scratch(kind):
    m = ps.load_model(kind)
    entries = seed_library(m)
    assert entries
    for e in entries:  # each under the formulation it was found with, in its layout
        free = len(e["decision"]) == len(ps.decision_names(m, with_torques=True, timing="free"))
        form = replace(e["formulation"], timing="free" if free else "mean_speed")
        g = ps.evaluate_gait(m, e["speed"], e["stride_frequency"], e["decision"], table=False, samples_per_step=4,
                             formulation=form)
        assert g.feasible == e["found_feasible"], [v.to_dict() for v in g.violations]
        recheck(json.loads(g.to_json()))


@pytest.mark.parametrize("formulation", [LEGACY, DEFAULT], ids=["legacy", "default"])
@pytest.mark.parametrize(("kind", "speed", "sf"), [("rigid", 7.5, 1.5), ("articulated", 7.5, 3.0)])
def test_quick_search_finds_feasible_gait_at_reference_point(kind, speed, sf, formulation):
    r = ps.search_gait(kind, speed, sf, budget="quick", rng=0, progress=False, formulation=formulation)
    assert r.best.feasible, [v.to_dict() for v in r.best.violations]
    assert r.seed_origin == "library"
    assert r.refinement is not None  # the default search ends with the local refinement
    # stage 2 starts from stage 1's best and keeps it feasible, so its CoT can only go down;
    # the result is never dearer than the feasible seed it started from
    assert r.stages["selection"].feasible
    assert r.best.cost_of_transport <= r.stages["selection"].cost_of_transport + 1e-9
    m = ps.load_model(kind)
    starts = [ps.evaluate_gait(kind, speed, sf, with_timing(m, speed, sf, x, formulation.timing), table=False,
                               formulation=formulation)
              for x in library_seeds(m, speed, sf, formulation)]
    # the search scored every shipped seed first, so it ends no dearer than the cheapest feasible one
    assert r.best.cost_of_transport <= min(g.cost_of_transport for g in starts if g.feasible) + 1e-6
    recheck(json.loads(r.best.to_json()))
