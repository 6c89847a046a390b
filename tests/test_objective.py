"""The one objective wrapper of the optimisers: budget, mask and scale, best so far, early stop."""

from __future__ import annotations

import numpy as np
import pytest

from pinospine.objective import BudgetedObjective, Stop


def test_budget_mask_scale_best_and_stop():
    seen = []

    def value(x):
        seen.append(x.copy())
        return float(np.sum((x - 1.0) ** 2)), x.sum()

    fixed = np.array([5.0, 0.0, 7.0])
    obj = BudgetedObjective(value, 3, fixed=fixed, mask=np.array([False, True, False]), scale=np.array([0.5]))
    assert obj(np.array([2.0])) == pytest.approx(16 + 0 + 36)  # x = [5, 0 + 2 * 0.5, 7]
    np.testing.assert_array_equal(seen[-1], [5.0, 1.0, 7.0])
    obj(np.array([10.0]))
    assert obj.best_f == pytest.approx(52.0) and obj.best_result == pytest.approx(13.0)
    np.testing.assert_array_equal(obj.best_x, [5.0, 1.0, 7.0])
    obj(np.array([0.0]))
    with pytest.raises(Stop):  # the budget is spent: no fourth evaluation
        obj(np.array([0.0]))
    assert obj.count == 3 and len(seen) == 3
    stopper = BudgetedObjective(lambda x: (float(x[0]), None), 10, stop=lambda f, _: f <= 0.0)
    stopper(np.array([3.0]))
    with pytest.raises(Stop):
        stopper(np.array([-1.0]))
    assert stopper.best_f == -1.0  # recorded before it stopped
