"""The study's outputs: CSV summaries and exports from a results database, and docs/study.md
computed from them (its numbers are the CSV's, its fits an independent least-squares line)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pinospine as ps
from pinospine import study, study_report
from pinospine.store import ResultStore


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    root = tmp_path_factory.mktemp("study")
    p = study.paths("legacy", root)
    p["db"].parent.mkdir(parents=True)
    ps.sweep(["rigid", "articulated"], [7.5], {"rigid": [1.5], "articulated": [3.0]}, budget=4, db=p["db"],
             workers=1, progress=False, refine=False, formulation=study.VARIANTS["legacy"].formulation)
    assert study.write_outputs("legacy", root) == 2
    return root


def test_outputs_hold_every_stored_point(root):
    rows = study.read_summary("legacy", root)
    assert {(r["model"], r["speed"], r["stride_frequency"]) for r in rows} == {("rigid", 7.5, 1.5),
                                                                               ("articulated", 7.5, 3.0)}
    with ResultStore(study.paths("legacy", root)["db"], readonly=True) as store:
        for r in rows:
            stored = store.get(r["model"], r["speed"], r["stride_frequency"],
                               formulation=study.VARIANTS["legacy"].formulation)
            assert r["cost_of_transport"] == pytest.approx(stored.cost_of_transport, rel=1e-15)
            assert bool(r["feasible"]) == bool(stored.feasible)
    fresh = root / "fresh.sqlite"
    with ResultStore(fresh) as store:  # the export alone restores the points (a new machine)
        assert store.import_rows(study.paths("legacy", root)["export"]) == 4


def test_report_numbers_come_from_the_summaries(root):
    text = study_report.render(root)
    rows = study.read_summary("legacy", root)
    for r in rows:
        if r["feasible"]:
            assert f"{r['cost_of_transport']:.4f}" in text
    assert "Not computed yet." in text  # the variants without a summary say so
    assert "`default`" in text and "not run yet" in text


def test_impulse_limited_cot_is_the_crossing_of_two_fitted_lines():
    rows = [{"model": "rigid", "speed": 7.5, "stride_frequency": sf, "feasible": 1.0,
             "max_vertical_impulse": 80.0 - 20.0 * sf, "cost_of_transport": 0.1 + 0.05 * sf}
            for sf in (1.2, 1.5, 1.8, 2.1)]
    sf, cot = study_report.impulse_limited_cot(rows, "rigid", 7.5)
    assert sf == pytest.approx(1.5) and cot == pytest.approx(0.175)
    assert study_report.impulse_limited_cot(rows[:2], "rigid", 7.5) is None  # too few points
    assert study_report.crossover({6.0: 1.5, 7.0: 0.5}) == pytest.approx(6.5)
    assert study_report.crossover({6.0: 1.5, 7.0: 1.2}) is None
    rat = study_report.ratios([dict(r, model=m, cost_of_transport=c) for r in rows[:1]
                               for m, c in (("rigid", 0.2), ("articulated", 0.3))], [7.5])
    assert rat[7.5] == pytest.approx(1.5)
    assert math.isfinite(np.mean(list(rat.values())))


def test_sweep_figures_draw_the_feasible_points():
    import matplotlib

    matplotlib.use("Agg")
    from pinospine.sweep_figures import (
        plot_best_cot_against_speed,
        plot_cot_against_stride_frequency,
        plot_vertical_impulse_against_stride_frequency,
    )

    rows = [{"model": m, "speed": s, "stride_frequency": f, "feasible": 1.0, "cost_of_transport": 0.1 * f + 0.01 * s,
             "max_vertical_impulse": 40.0 + 5 * f, "physical": 1}
            for m in ("rigid", "articulated") for s in (6.0, 7.5) for f in (1.2, 1.5, 1.8)]
    rows.append(dict(rows[0], feasible=0.0, cost_of_transport=0.0001))  # infeasible: never drawn
    for fig in (plot_cot_against_stride_frequency(rows, "rigid"),
                plot_vertical_impulse_against_stride_frequency(rows, "articulated"),
                plot_best_cot_against_speed({"default": rows})):
        ax = fig.axes[0]
        assert ax.get_xlabel() and ax.get_ylabel()
        fig.canvas.draw()
        pixels = np.asarray(fig.canvas.buffer_rgba())
        assert pixels[..., :3].std() > 10  # not blank
    ys = [y for line in plot_cot_against_stride_frequency(rows, "rigid").axes[0].lines for y in line.get_ydata()]
    assert min(ys) > 0.001  # the infeasible point's CoT is not plotted


def test_convergence_refuses_unknown_budgets_and_models(tmp_path):
    from pinospine import study

    with pytest.raises(ValueError, match="budgets: each must be one of quick, standard, paper; got 'huge'"):
        study.convergence(0.0, root=tmp_path, budgets=("huge",), progress=False)
    with pytest.raises(ValueError, match="points: models must be among rigid, articulated; got 'cat'"):
        study.convergence(0.0, root=tmp_path, points={"cat": ((6.0, 1.2),)}, progress=False)
    assert set(study.CONVERGENCE_PAPER_POINTS) == set(study.CONVERGENCE_POINTS)
    for m, pts in study.CONVERGENCE_PAPER_POINTS.items():
        assert set(pts) <= set(study.CONVERGENCE_POINTS[m])


def test_convergence_adds_the_common_grid_points_only_where_the_grid_has_them():
    from pinospine import study

    assert study.convergence_points("default") == study.CONVERGENCE_POINTS  # the dissertation's grid
    common = study.convergence_points("absolute_power")  # common_grid's stride frequencies
    for m, pts in study.CONVERGENCE_POINTS.items():
        assert common[m] == pts + study.CONVERGENCE_COMMON_POINTS[m]
    # the thin grid (every other speed) of absolute_power_ankle_min_stance has 6 m/s but not 7.5 m/s
    thin = study.convergence_points("absolute_power_ankle_min_stance")
    assert thin["rigid"] == study.CONVERGENCE_POINTS["rigid"] + ((6.0, 3.9),)
    assert thin["articulated"] == study.CONVERGENCE_POINTS["articulated"] + ((6.0, 1.5),)


def _row(model, speed, sf, cot, feasible=True, stance=0.1, imp=20.0):
    return {"model": model, "speed": speed, "stride_frequency": sf, "feasible": 1.0 if feasible else 0.0,
            "cost_of_transport": cot, "stance_fraction": stance, "max_vertical_impulse": imp}


def test_matched_table_compares_the_shared_stride_frequencies_and_flags_the_edges():
    rows = [_row("rigid", 6.0, 1.5, 0.2), _row("rigid", 6.0, 3.0, 0.1), _row("rigid", 6.0, 2.1, 0.4),
            _row("articulated", 6.0, 1.5, 0.1), _row("articulated", 6.0, 3.0, 0.15),
            _row("articulated", 6.0, 2.2, 0.01), _row("articulated", 6.0, 2.6, 0.5, feasible=False)]
    text = study_report.matched_table(rows, (6.0,), {"rigid": (1.5, 2.1, 3.0), "articulated": (1.5, 2.2, 2.6, 3.0)})
    line = [r for r in text.splitlines() if r.startswith("| 6 |")][0]
    cells = [c.strip() for c in line.strip("|").split("|")]
    # shared 1.5 and 3.0: ratios 0.5 and 1.5 -> median 1.00, cheaper at one; rigid best at 3.0 = its
    # top, articulated best at 2.2 (not an edge of 1.5-3.0)
    assert cells == ["6", "2", "1", "1.00", "0.50–1.50", "3 (top)", "2.2"]
    assert study_report.matched_table(rows, (6.0,), {"rigid": (1.2,), "articulated": (2.2,)}) == ""
    assert study_report.stance_ms(_row("rigid", 6.0, 2.0, 0.1, stance=0.1)) == pytest.approx(25.0)


def test_option_section_compares_a_variant_with_its_baseline_at_the_points_feasible_in_both():
    base = [_row("rigid", 6.0, 1.5, 0.2), _row("rigid", 6.0, 2.1, 0.1), _row("articulated", 6.0, 2.2, 0.1),
            _row("articulated", 6.0, 2.66, 0.05, feasible=False)]
    var = [_row("rigid", 6.0, 1.5, 0.1), _row("rigid", 6.0, 2.1, 0.3), _row("articulated", 6.0, 2.2, 0.2),
           _row("articulated", 6.0, 2.66, 0.01)]
    text = study_report.option_section({"mean_speed": var, "default_searched": base})
    rigid = [r for r in text.splitlines() if r.startswith("| `mean_speed` | rigid")][0]
    assert "| 2 (+0, −0) | 1.75 | 1.12–2.37 | 0.50–3.00 | 0 |" in rigid  # ratios 0.5 and 3.0: median 1.75
    art = [r for r in text.splitlines() if r.startswith("| `mean_speed` | articulated")][0]
    assert "| 1 (+1, −0) | 2.00 |" in art
    # the per-speed ratio over the points feasible in both: articulated 0.2 / rigid 0.1 under the
    # variant, 0.1 / 0.1 under the baseline (the 2.66 point, feasible in the variant only, is left out)
    assert "`mean_speed` against `default_searched`: 6: 2.00 (1.00) m/s" in text
    assert study_report.option_section({}).startswith("Not computed yet")


def test_pooled_section_takes_the_least_cot_of_independent_searches_and_counts_shared_gaits_once():
    from pinospine.study_effort import pooled_section, pooled_variants

    assert {"default_searched", "default_paper", "common_grid"} <= set(pooled_variants())
    assert "min_stance" not in pooled_variants() and "legacy" not in pooled_variants()
    searched = [_row("rigid", 6.0, 1.5, 0.2), _row("rigid", 6.0, 2.1, 0.4), _row("articulated", 6.0, 2.2, 0.1)]
    paper = [_row("rigid", 6.0, 1.5, 0.1), _row("rigid", 6.0, 2.1, 0.8), _row("articulated", 6.0, 2.2, 0.3)]
    common = searched + [_row("articulated", 6.0, 5.7, 0.04)]  # default_searched's gaits, one point more
    text = pooled_section({"default_searched": searched, "default_paper": paper, "common_grid": common})
    lines = text.splitlines()
    rigid = [r for r in lines if r.startswith("| rigid | 6 |")][0]
    assert "| 0.100 | 1.5 | `default_paper` | 2 | 0.100–0.200 |" in rigid
    art = [r for r in lines if r.startswith("| articulated | 6 |")][0]
    assert "| 0.040 | 5.7 | `common_grid` | 1 | 0.040–0.040 |" in art
    assert "6: 0.40 m/s" in text  # 0.04 / 0.1
    # on the dissertation's ranges the articulated 5.7 /s gait is left out: 0.1 (2.2) / 0.1 (1.5)
    assert "strides/s; in brackets the articulated and the rigid best's stride frequency): 6: 1.00 (2.2 / 1.5) m/s" \
        in text
    # disagreement: rigid 1.5 (0.2 / 0.1) and 2.1 (0.8 / 0.4): both 2.0; articulated 2.2: 3.0
    assert "| rigid | 2 | 2.00 | 2.00 | 2.00 |" in text
    assert "| articulated | 1 | 3.00 | 3.00 | 3.00 |" in text
    assert "| `default_searched` | rigid | 2 | 1.50 | 1 | 1 |" in text  # 0.2/0.1 and 0.4/0.4
    assert not any(r.startswith("| `common_grid`") for r in lines)  # its shared gaits count for default_searched
    assert pooled_section({"default_searched": searched}).startswith("Not computed yet")


def test_a_variant_that_extends_another_starts_from_its_points_and_searches_only_the_added_ones(root, monkeypatch):
    """Variant.extends: every run imports the extended variant's export into the variant's store
    (the same formulation: its points count as finished, a point stored better here is kept); a
    new machine resumes from the variant's own export; a formulation that differs, or an
    extended variant not run yet, is refused. Here `legacy`'s two points (7.5 m/s) under a
    variant on the whole grid plus one stride frequency per model, with no time to search
    (minutes=1e-9): the store and outputs hold the imported points, every other point pending."""
    import dataclasses

    from pinospine.formulation import Formulation

    base = study.VARIANTS["legacy"]
    ext = dataclasses.replace(base, name="legacy_ext", extends="legacy", thin=False,
                              extra_frequencies=(("rigid", (4.2,)), ("articulated", (3.0,))))
    monkeypatch.setitem(study.VARIANTS, "legacy_ext", ext)
    grid = sum(len(ext.speeds()) * len(ext.frequencies(m)) for m in ("rigid", "articulated"))
    out = study.run_variant("legacy_ext", 1e-9, root=root, workers=1, progress=False)
    assert out["imported"] == 4 and out["done"] == 0
    assert out["skipped"] == 2 and out["pending"] == grid - 2  # the imported points are finished
    rows = study.read_summary("legacy_ext", root)
    legacy = {(r["model"], r["speed"], r["stride_frequency"]): r for r in study.read_summary("legacy", root)}
    assert {(r["model"], r["speed"], r["stride_frequency"]) for r in rows} == set(legacy)
    for r in rows:
        old = legacy[r["model"], r["speed"], r["stride_frequency"]]
        assert r["feasible"] == old["feasible"]
        assert r["cost_of_transport"] == old["cost_of_transport"] or not (r["feasible"] or old["feasible"])
    # its own points: none (every row is the extended variant's)
    from pinospine.study_effort import not_extended

    assert not_extended(rows, study.read_summary("legacy", root)) == []
    assert len(not_extended(rows, [])) == 2
    # a second run imports nothing new; a new machine resumes from the variant's own export
    assert study.run_variant("legacy_ext", 1e-9, root=root, workers=1, progress=False)["imported"] == 0
    study.paths("legacy_ext", root)["db"].unlink()
    assert study.run_variant("legacy_ext", 1e-9, root=root, workers=1, progress=False)["imported"] == 4
    bad = dataclasses.replace(ext, name="legacy_bad", formulation=Formulation(cost="joint_work"))
    monkeypatch.setitem(study.VARIANTS, "legacy_bad", bad)
    with pytest.raises(ps.PinospineError, match="extends 'legacy', whose formulation differs"):
        study.run_variant("legacy_bad", 1e-9, root=root, workers=1, progress=False)
    monkeypatch.setitem(study.VARIANTS, "legacy_unrun", dataclasses.replace(base, name="legacy_unrun"))
    monkeypatch.setitem(study.VARIANTS, "legacy_ext2", dataclasses.replace(ext, name="legacy_ext2",
                                                                           extends="legacy_unrun"))
    with pytest.raises(ps.PinospineError, match="run that first"):
        study.run_variant("legacy_ext2", 1e-9, root=root, workers=1, progress=False)


def test_the_best_on_the_dissertations_ranges_leaves_out_the_added_stride_frequencies():
    """study_ranges.dissertation_range_table: each back's best among its own dissertation stride
    frequencies (rigid 0.9-3.0, articulated 2.2-4.5 /s), against the whole grid's ratio."""
    rows = [_row("rigid", 6.0, 1.5, 0.2), _row("rigid", 6.0, 3.9, 0.1), _row("articulated", 6.0, 1.5, 0.05),
            _row("articulated", 6.0, 2.2, 0.15), _row("articulated", 6.0, 2.43, 0.01, feasible=False)]
    line = [r for r in study_report.dissertation_range_table(rows, (6.0,)).splitlines() if r.startswith("| 6 |")][0]
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells == ["6", "0.2000 (1.5)", "0.1500 (2.2)", "0.75", "0.50"]  # 0.15 / 0.2; 0.05 / 0.1


def test_every_variant_that_extends_another_holds_its_grid_and_formulation():
    """A variant with ``extends`` is searched by the sweep (no ``source``), under the extended
    variant's formulation, on a grid that holds the extended variant's."""
    for name, v in study.VARIANTS.items():
        if v.extends is None:
            continue
        other = study.VARIANTS[v.extends]
        assert v.source is None and v.formulation == other.formulation, name
        assert set(other.speeds()) <= set(v.speeds()), name
        for m in ("rigid", "articulated"):
            assert {round(f, 6) for f in other.frequencies(m)} <= {round(f, 6) for f in v.frequencies(m)}, (name, m)
