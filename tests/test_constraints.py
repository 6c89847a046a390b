"""The constraint table: one declaration read by the checks, the violation measure, the
selection objective and the documentation."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pinospine as ps
from pinospine.constraints import CONSTRAINTS, FRICTION, IMPULSE_LIMIT, excess

ROOT = Path(__file__).resolve().parents[1]


def test_docs_tables_are_generated_from_the_package():
    out = subprocess.run([sys.executable, str(ROOT / "tools" / "docs_tables.py"), "--check"], capture_output=True,
                         text=True, cwd=ROOT)
    assert out.returncode == 0, out.stdout + out.stderr


@pytest.mark.parametrize("name", list(CONSTRAINTS))
def test_excess_grows_past_the_bound_on_the_declared_side(name):
    c = CONSTRAINTS[name]
    bound = 1.0 if c.bound is None else c.bound
    outward = -1.0 if c.side == "lower" else 1.0
    if name == "fixed_point":  # a log measure: a failed solve ranks behind every converged one
        assert excess(name, 1e-6, bound) > 10.0
        assert excess(name, 1e-3, bound) > excess(name, 1e-6, bound)
        return
    assert excess(name, bound - outward * c.scale, bound) == 0.0
    assert excess(name, bound + outward * c.scale, bound) == pytest.approx(1.0)
    assert excess(name, math.nan, bound) == 30.0
    assert c.violated(bound + outward * (c.tolerance + 1e-3 * c.scale), bound)
    assert not c.violated(bound + outward * 0.5 * c.tolerance, bound)
    assert c.violated(math.nan, bound)


def test_every_reported_violation_is_a_declared_constraint():
    names = set()
    for kind, sf in (("rigid", 1.5), ("articulated", 3.0)):
        m = ps.load_model(kind)
        x0 = ps.default_seed(m, 7.5, sf)
        gen = np.random.default_rng(3)
        for _ in range(6):
            g = ps.evaluate_gait(m, 7.5, sf, x0 + gen.normal(0, 0.05, len(x0)), table=False, force_limit=10.0,
                                 closure="constraint")
            names |= {v.name for v in g.violations}
            for v in g.violations:
                c = CONSTRAINTS[v.name]
                if c.bound is not None and v.name != "fixed_point":
                    assert v.bound == c.bound
    assert names <= set(CONSTRAINTS)
    assert len(names) >= 4  # the probe did reach several constraints


def test_selection_objective_steps_at_the_declared_bounds():
    from pinospine.energetics import selection_objective
    from pinospine.models import TransitionImpulses
    from pinospine.records import TransitionResult

    def sm(ix, iz):
        imp = TransitionImpulses({}, np.array([ix, iz]), 0.0, np.zeros(3))
        t = TransitionResult("1b2", "front", None, None, None, imp, 0.0, {}, {})
        return selection_objective({"1b2": t}, {}, {})

    below, above = IMPULSE_LIMIT * (1 - 1e-9), IMPULSE_LIMIT * (1 + 1e-9)
    assert sm(0.0, above) / sm(0.0, below) == pytest.approx(5.0, rel=1e-6)  # c1: 0.1 -> 0.5
    iz = 10.0
    jump = sm(iz * FRICTION * (1 + 1e-9), iz) - sm(iz * FRICTION * (1 - 1e-9), iz)
    assert jump == pytest.approx((500.0 - 0.1) * FRICTION, rel=1e-3)  # c2: 0.1 -> 500
