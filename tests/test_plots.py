"""Figures are drawn from a gait and from its JSON alone."""

from __future__ import annotations

import json

import pinospine as ps
from pinospine.plots import plot_cot_map, save_gait_figures


def test_gait_figures_from_result_and_json(tmp_path):
    m = ps.load_model("articulated")
    g = ps.evaluate_gait(m, 7.5, 3.0, ps.default_seed(m, 7.5, 3.0), table=False)
    paths = save_gait_figures(g, tmp_path, "a_")
    assert [p.name for p in paths] == ["a_ground_forces.png", "a_energy.png", "a_work_shares.png",
                                       "a_stick_figures.png"]
    assert all(p.stat().st_size > 5000 for p in paths)
    doc = json.loads(g.to_json())
    again = save_gait_figures(doc, tmp_path / "from_json")
    assert all(p.stat().st_size > 5000 for p in again)


def test_cot_map():
    rows = [{"model": "rigid", "speed": 7.5, "stride_frequency": f, "stage": "optimisation",
             "cost_of_transport": 0.2 + 0.01 * f, "feasible": f > 2} for f in (1.5, 2.0, 2.5)]
    fig = plot_cot_map(rows)
    assert len(fig.axes[0].lines) >= 1
