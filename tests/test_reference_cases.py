"""Formal'sky's 1.2 m/s bound (§3.1.5-3.1.6): stance ground forces."""

from __future__ import annotations

import numpy as np
import pytest

from pinospine.reference_cases import formalsky_bound, formalsky_configurations


def single_hump(fz: np.ndarray, slack: float = 0.5) -> bool:
    """Rises (within ``slack`` N) to one interior maximum, then falls."""
    k = int(np.argmax(fz))
    if k == 0 or k == len(fz) - 1:
        return False
    rising = np.all(np.diff(fz[: k + 1]) > -slack)
    falling = np.all(np.diff(fz[k:]) < slack)
    return bool(rising and falling)


@pytest.mark.parametrize("kind", ["rigid", "articulated"])
def test_formalsky_forces_compressive(kind):
    stances = formalsky_bound(kind, 1.2)
    assert [s.phase for s in stances] == ["rear_stance", "front_stance"]
    for s in stances:
        assert s.fixed_point.converged, s.fixed_point.reason
        assert np.all(s.trajectory.ground_force[:, 1] > 0.0), s.phase


@pytest.mark.parametrize(("kind", "phase"), [("rigid", "rear_stance"), ("rigid", "front_stance"),
                                             ("articulated", "front_stance")])
def test_formalsky_single_hump(kind, phase):
    (s,) = [s for s in formalsky_bound(kind, 1.2) if s.phase == phase]
    assert single_hump(s.trajectory.ground_force[:, 1])


def test_articulated_rear_stance_shape_is_known_departure():
    """Measured, documented in docs/verification.md: the passive articulated rear stance at
    1.2 m/s dips by a few per cent before its hump (the free spine lets the front half swing)."""
    (s,) = [s for s in formalsky_bound("articulated", 1.2) if s.phase == "rear_stance"]
    fz = s.trajectory.ground_force[:, 1]
    assert not single_hump(fz)
    assert fz.min() > 0.6 * fz.max()


def test_table_signs():
    import pinospine as ps

    a0, aT = formalsky_configurations(ps.load_model("rigid"))
    np.testing.assert_allclose(np.rad2deg(a0), [0, 10, 20, -10, -20])
    np.testing.assert_allclose(np.rad2deg(aT), [0, -20, -10, 20, 10])
