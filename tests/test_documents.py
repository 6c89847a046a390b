"""Gait documents are validated field by field before anything uses them (issue: bad input
never becomes a plausible number)."""

from __future__ import annotations

import copy
import json

import pytest

import pinospine as ps


@pytest.fixture(scope="module")
def doc():
    m = ps.load_model("rigid")
    g = ps.evaluate_gait(m, 7.5, 1.5, ps.default_seed(m, 7.5, 1.5), table=False, samples_per_step=1)
    assert g.complete
    return json.loads(g.to_json())


def test_a_written_document_loads(doc):
    loaded = ps.load_gait(copy.deepcopy(doc))
    assert loaded.phases["2"]["q0"].shape == (7,)


def _set(d, path, value):
    keys = path.split(".")
    for k in keys[:-1]:
        d = d[int(k)] if k.isdigit() else d[k]
    last = keys[-1]
    if value is KeyError:
        del d[last]
    elif last.isdigit():
        d[int(last)] = value
    else:
        d[last] = value


@pytest.mark.parametrize(("path", "value", "needle"), [
    ("schema", "other/1", "schema"),
    ("speed", KeyError, "speed: missing"),
    ("speed", -2.0, "speed: expected a positive number"),
    ("stride_frequency", "fast", "stride_frequency: expected a number"),
    ("kind", "cheetah", "kind"),
    ("coordinates", ["x", "z"], "coordinates"),
    ("decision", [0.0] * 5, "decision"),
    ("phases.1.q0", [0.0] * 6, r"phases\[1\].q0: expected 7 finite numbers"),
    ("phases.1.q0.3", None, r"phases\[1\].q0\[3\]"),
    ("phases.2.kind", "rear_stance", r"phases\[2\].kind"),
    ("phases.0.label", "2", "cycle order"),
    ("transitions.4.foot", "rear", r"transitions\[4\].foot"),
    ("transitions.0.impulses.force", None, r"transitions\[0\].impulses.force"),
    ("transitions.1.qd_after", [1.0] * 8, r"transitions\[1\].qd_after"),
    ("formulation.timing", "fast", "formulation"),
    ("cost_of_transport", None, "cost_of_transport"),
    ("feasible", "yes", "feasible"),
])
def test_a_malformed_document_is_refused_naming_the_field(doc, path, value, needle):
    bad = copy.deepcopy(doc)
    _set(bad, path, value)
    with pytest.raises(ps.PinospineError, match=needle):
        ps.load_gait(bad)
    with pytest.raises(ps.PinospineError, match=needle):  # the figures and the playback read it the same way
        from pinospine.documents import gait_document

        gait_document(bad)


def test_nan_arrays_are_refused_before_any_figure(doc, tmp_path):
    bad = copy.deepcopy(doc)
    bad["phases"][0]["q1"][2] = float("nan")
    path = tmp_path / "g.json"
    path.write_text(json.dumps(bad))
    with pytest.raises(ps.PinospineError, match=r"phases\[0\].q1\[2\]"):
        ps.load_gait(path)
