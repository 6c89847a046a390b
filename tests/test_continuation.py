"""Coverage machinery: the frontier's order and retries, neighbour seeds, the budget ladder,
better-result replacement in the store, and the export / import a study chunk is committed in."""

from __future__ import annotations

import json

import pytest

import pinospine as ps
from pinospine.continuation import Frontier, PointPolicy, grid_distance, neighbour_seeds
from pinospine.formulation import LEGACY
from pinospine.store import ResultStore


def test_frontier_grows_from_feasible_points_and_retries_once():
    pts = [(6.0, 1.2), (6.5, 1.2), (7.0, 1.2), (7.5, 1.2), (7.5, 1.5)]
    fr = Frontier((7.5, 1.5), list(pts))
    assert fr.take() == (7.5, 1.5)  # nothing feasible yet: the reference point first
    assert fr.finish((7.5, 1.5), False, 1) == []  # infeasible, no feasible neighbour: no retry
    fr.running.clear()
    nxt = fr.take()
    assert nxt == (7.5, 1.2)  # nearest to the reference
    again = fr.finish(nxt, True, 1)
    assert again == [(7.5, 1.5)]  # a new feasible neighbour: the failed point is queued again
    assert fr.retries[(7.5, 1.5)] == 1
    # one step from the feasible point: the retried reference point (nearest the reference) first
    assert fr.priority((7.0, 1.2))[0] == fr.priority((7.5, 1.5))[0] == 1.0  # ties, though 0.3 / 0.3 != 1
    assert fr.take() == (7.5, 1.5)
    assert fr.finish((7.5, 1.5), False, 1, seeded_from={(7.5, 1.2)}) == []  # retried once: no more
    assert fr.take() == (7.0, 1.2)
    assert grid_distance((7.0, 1.2), (7.5, 1.5)) == pytest.approx(2 ** 0.5)


def test_a_point_that_fails_while_a_neighbour_became_feasible_is_retried():
    fr = Frontier((7.5, 1.5), [(7.5, 1.5), (7.5, 1.8)])
    a, b = fr.take(), fr.take()  # both run at once: b had no feasible seed
    assert fr.finish(a, True, 1, seeded_from=()) == []
    assert fr.finish(b, False, 1, seeded_from=()) == [b]  # a finished feasible while b ran
    fr.take()
    assert fr.finish(b, False, 1, seeded_from={a}) == []  # seeded from a and still infeasible: done


def test_neighbour_seeds_prefer_feasible_and_near():
    rows = {(7.5, 1.5): {"feasible": True, "complete": True, "decision": [1.0]},
            (8.0, 1.5): {"feasible": False, "complete": True, "decision": [2.0]},
            (7.5, 1.8): {"feasible": True, "complete": True, "decision": [3.0]},
            (9.0, 3.0): {"feasible": True, "complete": True, "decision": [4.0]}}
    seeds = neighbour_seeds(rows, (8.0, 1.8))
    assert [s[0] for s in seeds] == ["neighbour@7.5,1.8", "neighbour@7.5,1.5"]
    only_bad = {(8.0, 1.5): rows[(8.0, 1.5)]}
    assert neighbour_seeds(only_bad, (8.0, 1.8)) == [("neighbour@8,1.5", [2.0])]


def test_point_policy_refuses_bad_values():
    with pytest.raises(ps.PinospineError, match="budget"):
        PointPolicy(budgets=("huge",))
    with pytest.raises(ps.PinospineError, match="constructive"):
        PointPolicy(constructive="sometimes")
    with pytest.raises(ps.PinospineError, match="rng"):
        PointPolicy(rng=-1)


def test_ladder_sweep_records_attempts_and_store_keeps_the_better_result(tmp_path):
    db = tmp_path / "s.sqlite"
    rep = ps.sweep(["rigid"], [7.5], [1.5, 1.8], budgets=(4, 6), db=db, workers=1, progress=False, refine=False,
                   formulation=LEGACY, max_retries=0)
    assert len(rep.done) == 2 and not rep.failed
    with ResultStore(db) as store:
        rows = store.points(formulation=LEGACY)
        assert len(rows) == 4
        for r in rows:
            attempts = json.loads(r["attempts"])
            assert r["restarts"] == len(attempts) - 1
            assert [a["budget"] for a in attempts] == ["4", "6"][:len(attempts)]
            assert [a["rng"] for a in attempts] == [0, 1][:len(attempts)]
        final = store.get("rigid", 7.5, 1.5, formulation=LEGACY)
        # a worse outcome never replaces a stored better one; a better one does
        worse = dict(final.row, feasible=0, cost_of_transport=9.0, violation_measure=5.0)
        worse.pop("id")
        assert store.put_point([worse], replace="better") == 0
        better = dict(final.row, feasible=1, cost_of_transport=0.01)
        better.pop("id")
        assert store.put_point([dict(better, stage="selection"), better], replace="better") == 2
        assert store.get("rigid", 7.5, 1.5, formulation=LEGACY).cost_of_transport == 0.01
        with pytest.raises(ps.PinospineError, match="replace"):
            store.put_point([better], replace="sometimes")


def test_export_and_import_round_trip(tmp_path):
    db, out, db2 = tmp_path / "a.sqlite", tmp_path / "a.jsonl.gz", tmp_path / "b.sqlite"
    ps.sweep(["rigid"], [7.5], [1.5], budget=4, db=db, workers=1, progress=False, refine=False, formulation=LEGACY)
    with ResultStore(db) as store:
        assert store.export_rows(out) == 2
        before = store.points(with_gait=True)
    with ResultStore(db2) as store:
        assert store.import_rows(out) == 2
        after = store.points(with_gait=True)
        assert store.import_rows(out) == 0  # already stored: nothing written twice
    strip = [{k: v for k, v in r.items() if k != "id"} for r in before]
    assert strip == [{k: v for k, v in r.items() if k != "id"} for r in after]
    with pytest.raises(ps.PinospineError, match="not a pinospine export"):
        (tmp_path / "bad.gz").write_bytes(b"nope")
        ResultStore(db2).import_rows(tmp_path / "bad.gz")


def test_retries_stay_on_the_grid_asked_for():
    fr = Frontier((7.5, 1.5), [(7.5, 1.5)], grid={(7.5, 1.5)})
    fr.done[(7.5, 1.8)] = False  # a stored point of another sweep
    p = fr.take()
    assert fr.finish(p, True, 1) == []  # the off-grid infeasible neighbour is not searched again


def test_retry_infeasible_searches_stored_infeasible_points_again(tmp_path):
    db = tmp_path / "r.sqlite"
    import sqlite3

    first = ps.sweep(["rigid"], [7.5], [1.5], budget=4, db=db, workers=1, progress=False, refine=False)
    assert len(first.done) == 1
    with sqlite3.connect(db) as c:  # as if the point had ended infeasible
        c.execute("UPDATE points SET feasible=0")
    again = ps.sweep(["rigid"], [7.5], [1.5], budget=4, db=db, workers=1, progress=False, refine=False)
    assert not again.done and len(again.skipped) == 1
    retried = ps.sweep(["rigid"], [7.5], [1.5], budget=4, db=db, workers=1, progress=False, refine=False,
                       retry_infeasible=True)
    assert len(retried.done) == 1


def test_neighbour_radius_follows_the_grid_spacing():
    from pinospine.continuation import NEIGHBOUR_RADIUS, neighbour_radius

    paper = [(s, f) for s in (6.0, 6.5, 7.0) for f in (1.2, 1.5, 1.8)]
    thin = [(s, f) for s in (6.0, 7.0, 8.0) for f in (0.9, 1.5, 2.1)]
    assert neighbour_radius(paper) == NEIGHBOUR_RADIUS
    assert neighbour_radius(thin) == pytest.approx(2 * NEIGHBOUR_RADIUS)  # every other point: twice as far
