"""The local refinement (pinospine.refinement, pinospine.refinement_pass): every constraint
check is recorded with its value, the refined gait is feasible, no dearer than its start and
passes the independent re-check, the method is deterministic, bad input is refused by name,
and a refinement pass over a store stores what it finds and resumes."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from recheck import recheck

import pinospine as ps
from pinospine.constraints import CONSTRAINTS, margin
from pinospine.errors import PinospineError
from pinospine.formulation import DEFAULT
from pinospine.refinement import MARGIN, variable_scales
from pinospine.refinement_pass import REFINED
from pinospine.store import ResultStore, search_rows

POINT = ("rigid", 7.5, 1.5)


@pytest.fixture(scope="module")
def annealed():
    """A quick default-formulation search (feasible) to refine."""
    r = ps.search_gait(*POINT, budget="quick", rng=0, progress=False, refine=False)
    assert r.best.feasible
    return r


def _violated_keys(g):
    return {(v.name, v.where) for v in g.violations if v.name != "fixed_point"}


def test_every_violation_is_a_check_with_negative_margin_and_feasible_means_all_non_negative(annealed):
    m = ps.load_model("rigid")
    gen = np.random.default_rng(3)
    gaits = [annealed.best]
    x0 = annealed.x
    for _ in range(12):  # perturbed strides: some feasible, most not
        x = x0 + gen.normal(0.0, 0.03, len(x0)) * variable_scales(m, len(x0), "free") * 10
        x[-2:] = np.clip(x[-2:], -60, 60)
        gaits.append(ps.evaluate_gait(m, 7.5, 1.5, x, table=False, formulation=DEFAULT))
    assert any(not g.feasible and g.complete for g in gaits)
    for g in gaits:
        checks = g.constraint_values
        assert checks, "every evaluation records its checks"
        assert {c.name for c in checks} <= set(CONSTRAINTS)
        negative = {(c.name, c.where) for c in checks if margin(c) < 0}
        # each reported violation is a check that failed (the range's where names the quantity)
        assert _violated_keys(g) <= negative, (_violated_keys(g) - negative)
        if g.complete:
            assert negative <= _violated_keys(g), (negative - _violated_keys(g))
        if g.feasible:
            assert all(margin(c) >= 0 for c in checks)


def test_margin_is_the_scaled_distance_inside_the_bound():
    from pinospine.constraints import Check

    c = CONSTRAINTS["stance_force_compressive"]
    assert margin(Check(c.name, "2", "lower", 50.0, 0.0)) == pytest.approx(50.0 / c.scale)
    assert margin(Check(c.name, "2", "lower", -20.0, 0.0)) == pytest.approx(-20.0 / c.scale)
    f = CONSTRAINTS["stance_friction"]
    assert margin(Check(f.name, "4", "upper", 0.5, f.bound)) == pytest.approx((f.bound - 0.5) / f.scale)
    assert margin(Check(f.name, "4", "upper", math.nan, f.bound)) == -30.0


def test_refinement_lowers_the_cost_keeps_feasibility_and_passes_the_independent_recheck(annealed):
    ref = ps.refine_gait(*POINT, annealed.x, budget=400)
    assert ref.start.feasible and ref.start.cost_of_transport == pytest.approx(annealed.best.cost_of_transport,
                                                                               rel=1e-9)
    assert ref.gait.feasible
    assert ref.improved, ref.status
    # measured: 0.412 -> 0.351 within 400 evaluations at this point under the actuator-work cost, the
    # default then
    # (0.193 -> 0.103 under eq. 3.11's; a slope annealing never walks)
    assert ref.gait.cost_of_transport < 0.9 * ref.start.cost_of_transport
    assert ref.evaluations <= 400
    assert all(margin(c) >= 0 for c in ref.gait.constraint_values)
    doc = json.loads(json.dumps(ref.gait.to_dict(), default=float))
    out = recheck(doc)
    assert out["cost_of_transport"] == pytest.approx(ref.gait.cost_of_transport, rel=1e-5)
    # deterministic
    again = ps.refine_gait(*POINT, annealed.x, budget=400)
    assert again.gait.cost_of_transport == ref.gait.cost_of_transport
    assert again.evaluations == ref.evaluations


def test_refinement_bad_input_is_refused_by_name(annealed):
    with pytest.raises(PinospineError, match="budget"):
        ps.refine_gait(*POINT, annealed.x, budget=0)
    with pytest.raises(PinospineError, match="x must be"):
        ps.refine_gait(*POINT, annealed.x[:-3])
    with pytest.raises(PinospineError, match="speed"):
        ps.refine_gait("rigid", -1.0, 1.5, annealed.x)
    with pytest.raises(PinospineError, match="refine"):
        ps.search_gait(*POINT, budget=8, refine="yes", progress=False)


def test_search_with_refine_records_it():
    r = ps.search_gait(*POINT, budget=60, rng=1, progress=False, refine=150)
    assert r.refinement is not None
    assert set(r.refinement) == {"evaluations", "iterations", "status", "improved", "cost_of_transport_before"}
    assert r.stage_evaluations["refinement"] == r.refinement["evaluations"] <= 150
    assert r.evaluations == sum(r.stage_evaluations.values())
    if r.refinement["improved"]:
        assert r.best.cost_of_transport < r.refinement["cost_of_transport_before"]
        assert any(h["stage"] == "refinement" for h in r.history)
    plain = ps.search_gait(*POINT, budget=60, rng=1, progress=False, refine=False)
    assert plain.refinement is None
    assert plain.best.cost_of_transport == pytest.approx(r.refinement["cost_of_transport_before"], rel=1e-12)


def test_refinement_pass_stores_better_gaits_and_resumes(annealed, tmp_path):
    db = tmp_path / "r.sqlite"
    with ResultStore(db) as store:
        store.put_point(search_rows(annealed, budget="quick", rng=0))
    out = ps.refine_store(db, budget=200, workers=1, progress=False, models=("rigid",))
    assert out["tried"] == 1 and out["refined"] == 1
    with ResultStore(db, readonly=True) as store:
        rows = store.points("rigid", with_gait=True)
    assert [r["stage"] for r in rows] == ["optimisation", "selection"]
    final = rows[0]
    assert final["budget"] == "quick" + REFINED
    assert final["cost_of_transport"] < annealed.best.cost_of_transport
    assert final["evaluations"] > annealed.evaluations
    attempts = json.loads(final["attempts"])
    assert attempts[-1]["budget"] == "refine" and attempts[-1]["start"] == "own"
    assert rows[1]["budget"] == "quick"  # the selection row is kept as it was
    # the stored gait re-evaluates to its number
    g = ps.reevaluate(json.loads(final["gait"]))
    assert g.feasible and g.cost_of_transport == pytest.approx(final["cost_of_transport"], rel=1e-6)
    # resumable: a refined point is skipped unless again
    assert ps.refine_store(db, budget=50, workers=1, progress=False, models=("rigid",))["tried"] == 0
    with pytest.raises(PinospineError, match="db"):
        ps.refine_store(tmp_path / "missing.sqlite")
    with pytest.raises(PinospineError, match="workers"):
        ps.refine_store(db, workers=0)


def test_put_point_always_replaces_in_one_transaction(annealed, tmp_path):
    db = tmp_path / "a.sqlite"
    rows = search_rows(annealed, budget="quick", rng=0)
    with ResultStore(db) as store:
        store.put_point(rows)
        worse = [dict(r, cost_of_transport=9.0) for r in rows]
        assert store.put_point(worse, replace="better") == 0
        assert store.put_point(worse, replace="always") == 2
        assert store.get(*POINT).cost_of_transport == 9.0
        with pytest.raises(PinospineError, match="always"):
            store.put_point(rows, replace="sometimes")


def test_margin_constant_is_small_against_every_scale():
    # the refinement keeps checks MARGIN inside their bounds in natural scale: far below any
    # physically meaningful distance (1e-3 x 100 N of force, x 10 deg of joint range)
    assert 0 < MARGIN <= 1e-2


def test_a_variant_from_another_formulations_gaits(annealed, tmp_path):
    """refine_store(from_formulation=...): the stored default gaits (absolute power) refined
    under eq. 3.11's cost and stored under that formulation, beside the source rows."""
    from pinospine.formulation import Formulation

    act = Formulation(cost="kinetic_energy")
    db = tmp_path / "v.sqlite"
    with ResultStore(db) as store:
        store.put_point(search_rows(annealed, budget="quick", rng=0))
    out = ps.refine_store(db, formulation=act, from_formulation=DEFAULT, budget=120, workers=1, progress=False,
                          models=("rigid",))
    assert out["tried"] == 1
    with ResultStore(db, readonly=True) as store:
        src = store.get(*POINT)
        new = store.get(*POINT, formulation=act)
        assert new is not None and src is not None
        assert new.row["budget"] == "quick" + REFINED and new.row["seed_origin"] == "variant"
        g = ps.reevaluate(json.loads(new.row["gait"]))
        assert g.formulation == act and g.feasible
        assert g.cost_of_transport == pytest.approx(new.cost_of_transport, rel=1e-6)
        # its start (the source gait under the new cost) is the selection row: no dearer than it
        start = store.get(*POINT, stage="selection", formulation=act)
        assert new.cost_of_transport <= start.cost_of_transport
    # resumable; a mismatched layout is refused
    assert ps.refine_store(db, formulation=act, from_formulation=DEFAULT, budget=50, workers=1, progress=False,
                           models=("rigid",))["tried"] == 0
    with pytest.raises(PinospineError, match="timing"):
        ps.refine_store(db, formulation=act, from_formulation=Formulation(timing="mean_speed"))


def test_a_neighbour_pass_resumes_without_repeating_its_neighbours(annealed, tmp_path):
    """With neighbours and again, a point is refined from a cheaper neighbour's gait once: a
    second pass (a killed pass started again) finds every neighbour already tried in the point's
    attempts and skips the point."""
    db = tmp_path / "n.sqlite"
    rows = search_rows(annealed, budget="quick", rng=0)
    # a neighbour half a metre per second faster whose stored gait claims to cost far less (so
    # that POINT, refined, never looks cheaper than it): a start for POINT (its decision is
    # converted by the continuation's timing rule)
    near = [dict(r, speed=8.0, cost_of_transport=r["cost_of_transport"] / 1000) for r in rows]
    with ResultStore(db) as store:
        store.put_point(rows)
        store.put_point(near)
    first = ps.refine_store(db, budget=40, workers=1, progress=False, models=("rigid",), neighbours=True, again=True)
    assert first["tried"] == 2
    with ResultStore(db, readonly=True) as store:
        attempts = json.loads(store.get(*POINT).row["attempts"])
    assert {a["start"] for a in attempts if a["budget"] == "refine"} >= {"own", "neighbour@8,1.5"}
    second = ps.refine_store(db, budget=40, workers=1, progress=False, models=("rigid",), neighbours=True,
                             again=True)
    assert second["tried"] == 0 and second["skipped"] == 2


@pytest.mark.parametrize("cost", ["actuator_work", "kinetic_energy", "joint_work", "absolute_power",
                                  "absolute_power_ankle"])
def test_the_epigraph_terms_add_up_to_the_cost_of_transport(annealed, cost):
    """The refinement's epigraph form (a slack per absolute value): smooth part plus the sum of
    the terms' absolute values is the gait's CoT; under the actuator work the terms are the joint
    impulses' works and half the ground's work at each stance transition (max(c, 0) = c/2 +
    |c/2|)."""
    from pinospine.refinement import cost_terms

    m = ps.load_model("rigid")
    g = ps.evaluate_gait(m, 7.5, 1.5, annealed.x, table=False, cost=cost)
    smooth, terms = cost_terms(m, g)
    assert smooth + np.abs(terms).sum() == pytest.approx(g.cost_of_transport, rel=1e-12)
    # joint works (and, under the actuator work, each stance transition's ground work, halved)
    n = {"actuator_work": len(g.transitions) * len(m.joints) + 4, "joint_work": len(g.transitions) * len(m.joints),
         "kinetic_energy": len(g.transitions) + 2, "absolute_power": len(g.transitions) * len(m.joints) + 4,
         # (the ankle's term and half the foot force's work at each of the four stance transitions)
         "absolute_power_ankle": len(g.transitions) * len(m.joints) + 4 + 4}[cost]
    assert len(terms) == n and np.any(terms < 0) and np.any(terms > 0)
    with pytest.raises(PinospineError, match="absolute"):
        ps.refine_gait(*POINT, annealed.x, budget=5, absolute="smooth")


def test_a_start_that_does_not_complete_is_refined_in_the_direct_form(annealed, monkeypatch):
    """From a stride that does not complete the epigraph's terms are unknown: the refinement
    runs in the direct form instead (it used to fail on the terms' length once a later stride
    completed). The refinement's first evaluation is made incomplete here (its fixed points
    fail); every later one is real."""
    import pinospine.refinement as refinement

    real = refinement.evaluate_gait
    calls = []

    def first_incomplete(*args, **kwargs):
        calls.append(1)
        g = real(*args, **kwargs)
        if len(calls) == 2:  # (the first is the start's dense evaluation, kept for the record)
            from dataclasses import replace as _replace

            g = _replace(g, complete=False)
        return g

    monkeypatch.setattr(refinement, "evaluate_gait", first_incomplete)
    ref = ps.refine_gait(*POINT, annealed.x, budget=40)
    assert ref.evaluations <= 40 and len(calls) > 3
    assert ref.gait.feasible


def _tool(name: str):
    """A script of tools/ loaded as a module."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "tools" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    return tool


def test_docs_search_refinement_forms_table_is_generated():
    """docs/search.md's table of the refinement's absolute-value forms is what
    tools/refinement_forms.py makes of the stored measurement (docs/study/refinement-forms.csv)."""
    tool = _tool("refinement_forms")
    assert tool.CSV.is_file()
    assert tool.main(["--check"]) == 0
    text = tool.DOC.read_text()
    for form in tool.FORMS:
        assert f"`{form}` at" in text


def test_docs_search_effort_table_is_generated():
    """docs/search.md's table of annealing against annealing + refinement is what
    tools/search_effort.py makes of the convergence searches (docs/study/convergence-default.csv)."""
    tool = _tool("search_effort")
    assert tool.CSV.is_file()
    assert tool.main(["--check"]) == 0
    assert "| rigid | `quick` |" in tool.table()


def test_exact_gradients_reach_a_cheaper_gait_in_fewer_evaluations(annealed):
    """The default (exact gradients, one evaluation an SLSQP iteration) against forward
    differences (one evaluation per free variable and iteration), same start and budget."""
    from pinospine.refinement import GRADIENTS

    assert GRADIENTS == "exact"
    exact = ps.refine_gait(*POINT, annealed.x, budget=400)
    diff = ps.refine_gait(*POINT, annealed.x, budget=400, gradients="differences")
    assert exact.improved and exact.gait.feasible
    assert exact.evaluations < diff.evaluations
    assert exact.gait.cost_of_transport <= diff.gait.cost_of_transport * 1.05
    with pytest.raises(PinospineError, match="gradients must be one of 'exact', 'differences'"):
        ps.refine_gait(*POINT, annealed.x, gradients="adjoint")


def test_refinement_is_the_default_of_the_search_the_sweep_and_the_cli():
    """Annealing + refinement won the measurement (docs/search.md), so it is what a search, a
    sweep and their commands do unless told otherwise; ``--no-refine`` / ``refine=False`` give
    annealing alone."""
    import inspect

    from pinospine.cli import build_parser
    from pinospine.continuation import PointPolicy

    assert inspect.signature(ps.search_gait).parameters["refine"].default is True
    assert inspect.signature(ps.sweep).parameters["refine"].default is True
    assert PointPolicy().refine is True
    parser = build_parser()
    base = {"search": ["search", "--speed", "7.5", "--stride-frequency", "1.5"], "sweep": ["sweep"], "demo": ["demo"]}
    for cmd, argv in base.items():
        assert parser.parse_args(argv).refine is True, cmd
        assert parser.parse_args([*argv, "--no-refine"]).refine is False, cmd


def _stored_absolute_power_gait(model="rigid", speed=9.0, sf=1.2):
    """The committed `absolute_power` export's stored rows of one point (both stages)."""
    import gzip
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "docs" / "study" / "absolute_power.jsonl.gz"
    with gzip.open(path, "rt") as f:
        rows = [json.loads(line) for line in f]
    return [r for r in rows if r["model"] == model and r["speed"] == speed and math.isclose(r["stride_frequency"], sf)]


def test_a_stored_gait_whose_fixed_points_a_fresh_evaluation_misses_is_refined_from_its_own_velocities(tmp_path):
    """The rigid 9 m/s, 1.2 strides/s `absolute_power` gait: evaluated fresh, Newton's method
    from the straight-line guess misses a phase's fixed point; seeded with the document's own
    phase velocities (gait.document_table) it re-finds them. A refinement pass from another
    formulation's gaits starts from them too (it stored this point as infeasible before), and
    ``retry_infeasible`` redoes a point stored infeasible."""
    from pinospine.formulation import Formulation
    from pinospine.gait import document_table
    from pinospine.refinement_pass import _refined_from, refine_point
    from pinospine.store import formulation_key

    rows = _stored_absolute_power_gait()
    final = next(r for r in rows if r["stage"] == "optimisation")
    assert final["feasible"]
    doc = json.loads(final["gait"])
    ankle = Formulation(cost="absolute_power_ankle")
    fresh = ps.evaluate_gait("rigid", 9.0, 1.2, doc["decision"], table=False, formulation=ankle)
    assert not fresh.complete and {v.name for v in fresh.violations} == {"fixed_point"}
    seeded = ps.evaluate_gait("rigid", 9.0, 1.2, doc["decision"], table=document_table(doc), formulation=ankle)
    assert seeded.complete and seeded.feasible
    # the same root as the stored one: the netted measure it was stored under agrees
    assert ps.reevaluate(doc).cost_of_transport == pytest.approx(final["cost_of_transport"], rel=1e-8)
    start = [("own", doc["decision"], None)]
    assert refine_point("rigid", 9.0, 1.2, start, ankle, budget=2, document=final["gait"])["start"].complete
    assert not refine_point("rigid", 9.0, 1.2, start, ankle, budget=2)["start"].complete
    # the pass: a point stored infeasible under the target formulation is skipped, unless retried
    db = tmp_path / "v.sqlite"
    src = Formulation(cost="absolute_power")
    with ResultStore(db) as store:
        store.put_point([{k: v for k, v in r.items()} for r in rows])
        stale = [{**r, "formulation": formulation_key(ankle), "feasible": 0} for r in rows]
        store.put_point(stale)
    kw = dict(formulation=ankle, from_formulation=src, budget=2, workers=1, progress=False, models=("rigid",))
    assert ps.refine_store(db, **kw)["tried"] == 0
    assert ps.refine_store(db, retry_infeasible=True, **kw)["tried"] == 1
    with ResultStore(db, readonly=True) as store:
        new = store.get("rigid", 9.0, 1.2, formulation=ankle)
        assert new.row["feasible"] and new.cost_of_transport == pytest.approx(seeded.cost_of_transport, rel=1e-6)
        # the source's attempts, the formulation mark, then this pass's: none of the source's
        # neighbour starts counts as tried under the new formulation
        attempts = json.loads(new.row["attempts"])
        marks = [i for i, a in enumerate(attempts) if a.get("budget") == "formulation"]
        assert len(marks) == 1 and attempts[marks[0]]["formulation"] == ankle.key()
        assert [a["start"] for a in attempts[marks[0] + 1:]] == ["own"]
        assert _refined_from(new.row) == {"own"}
    assert ps.refine_store(db, retry_infeasible=True, **kw)["tried"] == 0
    with pytest.raises(PinospineError, match="retry_infeasible .* give from_formulation"):
        ps.refine_store(db, formulation=ankle, retry_infeasible=True, workers=1, progress=False)


def test_the_starts_a_pass_tried_are_those_under_the_rows_own_formulation():
    """refinement_pass._refined_from: every refine start of a row searched under its formulation;
    of a row computed from another variant's gaits, only those after the formulation mark, and
    none when it was stored before the mark existed (its attempts are the source's)."""
    from pinospine.refinement_pass import _refined_from

    def row(attempts, origin="neighbour"):
        return {"attempts": json.dumps(attempts), "seed_origin": origin}

    own = {"budget": "refine", "start": "own"}
    nb = {"budget": "refine", "start": "neighbour@6,1.5"}
    mark = {"budget": "formulation", "formulation": "{}"}
    search = {"budget": "quick", "rng": 0}
    assert _refined_from(row([search, own, nb])) == {"own", "neighbour@6,1.5"}
    assert _refined_from(row([search, own, nb], origin="variant")) == set()
    assert _refined_from(row([search, nb, mark, own], origin="variant")) == {"own"}
    assert _refined_from(row([nb, mark, own, mark], origin="variant")) == set()
    assert _refined_from({"attempts": None}) == set()


def test_a_neighbours_pass_on_a_thin_grid_finds_the_neighbours(tmp_path):
    """On every other speed (8 and 9 m/s, two grid steps apart) the two stored `absolute_power`
    gaits at 1.2 strides/s are each other's neighbours (continuation.neighbour_radius scales the
    radius to the stored grid's spacing): the dearer one is refined from the cheaper one's gait
    too, and a second pass does not repeat it."""
    from pinospine.formulation import Formulation

    rows = _stored_absolute_power_gait(speed=9.0) + _stored_absolute_power_gait(speed=8.0)
    finals = [r for r in rows if r["stage"] == "optimisation"]
    assert len(finals) == 2 and all(r["feasible"] for r in finals)
    dear = max(finals, key=lambda r: r["cost_of_transport"])
    cheap = min(finals, key=lambda r: r["cost_of_transport"])
    db = tmp_path / "thin.sqlite"
    with ResultStore(db) as store:
        for sp in (8.0, 9.0):
            store.put_point([r for r in rows if r["speed"] == sp])
    kw = dict(formulation=Formulation(cost="absolute_power"), neighbours=True, again=True, budget=2, workers=1,
              progress=False, models=("rigid",))
    out = ps.refine_store(db, **kw)
    assert out["tried"] == 1  # the dearer point: the cheaper has no cheaper neighbour
    with ResultStore(db, readonly=True) as store:
        got = store.get("rigid", dear["speed"], 1.2, formulation=kw["formulation"])
        starts = [a.get("start") for a in json.loads(got.row["attempts"]) if a.get("budget") == "refine"]
        assert f"neighbour@{cheap['speed']:g},1.2" in starts
    assert ps.refine_store(db, **kw)["tried"] == 0
