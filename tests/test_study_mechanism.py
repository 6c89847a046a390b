"""The ground ledger (pinospine.study_mechanism) on committed study gaits, against laws it does
not use: the ankle impulse's work from the stance lower leg's absolute angular rate (the
conventions' angles, written out here), the vertical impulse a periodic stride needs, and the
absolute power's own split."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from test_study_results import _rows

import pinospine as ps
from pinospine.errors import PinospineError
from pinospine.gait import model_for
from pinospine.study_mechanism import (
    MECHANISM_COLUMNS,
    STANCE_TRANSITIONS,
    _selected,
    ledger,
    mechanism_rows,
    mechanism_section,
    read_mechanism,
)

STUDY = Path(__file__).resolve().parents[1] / "docs" / "study"
EXPORT = STUDY / "absolute_power.jsonl.gz"
# the stance lower leg's absolute angle is its torso segment's angle plus its leg angle
# (docs/conventions.md §1): indices of (torso segment, lower leg) per model and foot
LOWER_LEG = {"rigid": {"rear": (2, 3), "front": (2, 6)}, "articulated": {"rear": (2, 4), "front": (3, 7)}}


def _gaits(k: int = 3) -> list[dict]:
    """The gait documents of the first ``k`` feasible points of each model in the export."""
    return [json.loads(r["gait"]) for r in _rows(EXPORT, k)]


@pytest.fixture(scope="module")
def ledgers():
    if not EXPORT.exists():
        pytest.skip("absolute_power's results are not committed")
    out = []
    for doc in _gaits():
        res = ps.reevaluate(doc)
        m = model_for(ps.load_model(res.model), res.formulation)
        out.append((res, m, ledger(res, m)))
    return out


def test_the_ground_work_splits_into_the_foot_force_and_the_ankle_impulse(ledgers):
    for res, m, led in ledgers:
        for lab in STANCE_TRANSITIONS:
            t = res.transitions[lab]
            seg, low = LOWER_LEG[res.model][t.foot]
            omega = [qd[seg] + qd[low] for qd in (t.qd_before, t.qd_after)]
            ankle = t.impulses.ankle * (omega[0] + omega[1]) / 2.0
            assert led[f"{lab}_ankle_work"] == pytest.approx(ankle, abs=1e-7 * max(1.0, abs(ankle)))
            assert led[f"{lab}_foot_work"] + ankle == pytest.approx(led[f"{lab}_ground_work"], abs=1e-6)
            # the foot is pinned on one side of the jump: at rest before a lift-off, after a touchdown
            rest = t.qd_after if lab in ("1b2", "34") else t.qd_before
            assert max(abs(v) for v in m.foot_velocity(t.q, rest, t.foot)) < 1e-6


def test_a_periodic_stride_receives_its_weight_times_its_period_as_vertical_impulse(ledgers):
    for res, _m, led in ledgers:
        need = 24.0 * 9.81 / res.stride_frequency  # the models' 24 kg and g
        assert led["weight_impulse"] == pytest.approx(need, rel=1e-9)
        assert led["vertical_impulse_total"] == pytest.approx(need, rel=1e-6)


def test_the_ledger_adds_up_to_the_absolute_power(ledgers):
    for res, m, led in ledgers:
        parts = res.metrics["absolute_power_parts"]
        assert led["stance_work"] == pytest.approx(parts["2"] + parts["4"], abs=1e-6)
        assert led["ground_charged"] == pytest.approx(res.metrics["absolute_power_by_actuator"]["ground"], abs=1e-6)
        # the ankle actuated: the two channels of the contact charged apart, the joints and stances as before
        # (the ankle's |power| integrated through each impulse here, the lower leg's rate written out
        # from the conventions and moving linearly; the foot force's work from the foot's velocity)
        s = np.linspace(0.0, 1.0, 20001)
        ankle_abs = 0.0
        for lab in STANCE_TRANSITIONS:
            t = res.transitions[lab]
            seg, low = LOWER_LEG[res.model][t.foot]
            w0, w1 = (qd[seg] + qd[low] for qd in (t.qd_before, t.qd_after))
            p = np.abs(t.impulses.ankle * (w0 + s * (w1 - w0)))
            ankle_abs += float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(s)))
        by = res.metrics["absolute_power_ankle_by_actuator"]
        assert led["ankle_abs_work"] == pytest.approx(ankle_abs, rel=1e-6, abs=1e-6)
        assert by["ankle"] == pytest.approx(ankle_abs, rel=1e-6, abs=1e-6)
        assert by["ground"] == pytest.approx(sum(max(led[f"{lab}_foot_work"], 0.0) for lab in STANCE_TRANSITIONS),
                                             abs=1e-6)
        assert led["absolute_power_ankle_work"] == pytest.approx(
            led["joint_impulse_power"] + led["stance_work"] + ankle_abs + led["foot_push_work"], abs=1e-5)
        ground = [led[f"{lab}_ground_work"] for lab in STANCE_TRANSITIONS]
        assert led["ground_dissipated"] == pytest.approx(-sum(min(g, 0.0) for g in ground), abs=1e-9)
        # each transition's kinetic-energy change is the ground's work plus the joint impulses'
        for lab in STANCE_TRANSITIONS:
            t = res.transitions[lab]
            joints = sum(t.work_by_joint[j] for j in m.joints)
            assert t.kinetic_energy_change == pytest.approx(led[f"{lab}_ground_work"] + joints, abs=1e-6)
            bodies = led[f"{lab}_legs_energy_change"] + led[f"{lab}_torso_energy_change"]
            assert bodies == pytest.approx(t.kinetic_energy_change, abs=1e-6)


def test_an_incomplete_stride_has_no_ledger(ledgers):
    res, m, _ = ledgers[0]
    with pytest.raises(PinospineError, match="result: a complete stride"):
        ledger(dataclasses.replace(res, complete=False), m)


def test_the_selection_takes_each_backs_best_and_both_at_the_shared_frequency():
    rows = [dict(model=m, speed=6.0, stride_frequency=sf, cost_of_transport=c, feasible=1, complete=1)
            for m, sf, c in (("rigid", 1.5, 0.3), ("rigid", 3.9, 0.1), ("articulated", 1.5, 0.2),
                             ("articulated", 2.2, 0.25), ("articulated", 0.9, 0.05))]
    rows.append(dict(model="rigid", speed=6.0, stride_frequency=4.2, cost_of_transport=0.01, feasible=0, complete=1))
    got = [(r["model"], r["stride_frequency"], how) for r, how in _selected(rows)]
    assert got == [("rigid", 3.9, "best"), ("articulated", 0.9, "best"), ("rigid", 1.5, "shared"),
                   ("articulated", 1.5, "shared")]


def test_the_committed_mechanism_table_is_the_stored_gaits(tmp_path):
    committed = read_mechanism("absolute_power", STUDY.parents[1])
    if not committed:
        pytest.skip("no mechanism table committed")
    (tmp_path / "docs" / "study").mkdir(parents=True)
    (tmp_path / "docs" / "study" / EXPORT.name).symlink_to(EXPORT)
    fresh = mechanism_rows("absolute_power", tmp_path)
    assert len(fresh) == len(committed)
    for a, b in zip(fresh, committed, strict=True):
        for k in MECHANISM_COLUMNS:
            if k in ("model", "selection"):
                assert a[k] == b[k]
            else:
                assert math.isclose(float(a[k]), b[k], rel_tol=1e-5, abs_tol=1e-4), (a["model"], a["speed"], k)
    text = mechanism_section(STUDY.parents[1])
    assert text.count("\n") == len(committed) + 1 + sum(
        len(read_mechanism(n, STUDY.parents[1])) for n in ps.study.VARIANTS if n != "absolute_power")
    with (STUDY / "mechanism-absolute_power.csv").open(newline="") as f:
        assert tuple(csv.DictReader(f).fieldnames) == MECHANISM_COLUMNS
