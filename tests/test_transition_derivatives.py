"""Derivatives of a transition's impulses (``pinospine.transition_derivatives``) against central
differences of the public ``QuadrupedModel.transition_impulses`` (a separate code path: the
model API's lean solve, no derivative code)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import random_state

from pinospine.transition_derivatives import transition_derivatives


def _impulses(m, q, qd_b, qd_a, foot):
    imp = m.transition_impulses(q, qd_b, qd_a, foot, tolerance=math.inf)
    x = [imp.joints[j] for j in m.joints]
    if foot is not None:
        x += [*imp.force, imp.ankle]
    return np.array(x)


@pytest.mark.parametrize("foot", [None, "rear", "front"])
def test_transition_derivatives_match_central_differences(model, foot):
    rng = np.random.default_rng(5)
    q, qd_b = random_state(model, rng, spread=0.4, vscale=1.5)
    _, qd_a = random_state(model, rng, spread=0.4, vscale=1.5)
    d = transition_derivatives(model, q, qd_b, qd_a, foot)
    np.testing.assert_allclose(d.impulses, _impulses(model, q, qd_b, qd_a, foot), rtol=1e-12, atol=1e-12)
    assert len(d.names) == len(d.impulses) == d.d_q.shape[0]
    eps = 1e-6
    for which, exact in (("q", d.d_q), ("before", d.d_qd_before), ("after", d.d_qd_after)):
        fd = np.empty_like(exact)
        for k in range(model.n):
            e = np.zeros(model.n)
            e[k] = eps
            args = {"q": (q, qd_b, qd_a), "before": (q, qd_b, qd_a), "after": (q, qd_b, qd_a)}[which]
            plus = [a + e if i == {"q": 0, "before": 1, "after": 2}[which] else a for i, a in enumerate(args)]
            minus = [a - e if i == {"q": 0, "before": 1, "after": 2}[which] else a for i, a in enumerate(args)]
            fd[:, k] = (_impulses(model, *plus, foot) - _impulses(model, *minus, foot)) / (2 * eps)
        scale = np.abs(fd).max() + 1e-6
        print(f"{model.kind} {foot} {which}: {np.abs(exact - fd).max() / scale:.1e}")
        assert np.abs(exact - fd).max() <= 1e-6 * scale, (which, np.abs(exact - fd).max() / scale)


def test_transition_derivatives_refuse_bad_input():
    import pinospine as ps

    m = ps.load_model("rigid")
    q = np.zeros(m.n)
    with pytest.raises(ValueError, match="foot must be one of"):
        transition_derivatives(m, q, q, q, "middle")
    with pytest.raises(ValueError, match="qd_after"):
        transition_derivatives(m, q, q, q[:-1], None)
