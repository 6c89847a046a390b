"""The shipped URDFs carry the parameters of Tables 3.1 and 3.3 (read back through Pinocchio)."""

from __future__ import annotations

import pytest

import pinospine as ps

LEG = {"mass": 2.25, "inertia": 0.0173, "com_offset": 0.15}
TABLES = {
    "rigid": {"torso": {"mass": 15.0, "inertia": 0.4625, "com_offset": 0.0}},
    # Table 3.3 prints 0.0578; Appendix B uses Il3/8 = 0.0578125 exactly (docs/models.md)
    "articulated": {"rear_torso": {"mass": 7.5, "inertia": 0.4625 / 8, "com_offset": 0.15},
                    "front_torso": {"mass": 7.5, "inertia": 0.4625 / 8, "com_offset": 0.15}},
}


@pytest.mark.parametrize("kind", ["rigid", "articulated"])
def test_tables(kind):
    m = ps.load_model(kind)
    params = m.parameters()
    expected = dict(TABLES[kind])
    for side in ("rear", "front"):
        for seg in ("upper", "lower"):
            expected[f"{side}_{seg}_leg"] = LEG
    assert set(params) == set(expected)
    for body, values in expected.items():
        for key, v in values.items():
            assert params[body][key] == pytest.approx(v, abs=1e-12), (body, key)


def test_urdfs_shipped_with_package():
    for kind in ("rigid", "articulated"):
        path = ps.models.urdf_path(kind)
        assert path.is_file()
        assert "<robot" in path.read_text()
