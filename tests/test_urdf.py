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


def _broken(kind: str, old: str, new: str, count: int = 1) -> str:
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "urdf" / f"{kind}.urdf").read_text()
    assert old in text, old
    return text.replace(old, new, count)


@pytest.mark.parametrize(("old", "new", "needle"), [
    ('<mass value="15"/>', '<mass value="nan"/>', "finite positive mass"),  # urdfdom drops the inertial
    ('<mass value="15"/>', '<mass value="0"/>', "mass 0"),
    ('<mass value="15"/>', '<mass value="-3"/>', "mass -3"),
    ('iyy="0.4625"', 'iyy="-0.4625"', "positive-definite"),
    ('iyy="0.4625"', 'iyy="nan"', "positive-definite"),
    ('<axis xyz="0 1 0"/>', '<axis xyz="0 0 1"/>', "turn about the y axis"),
    ('<axis xyz="0 1 0"/>', '<axis xyz="0.3 0.95 0"/>', "turn about the y axis"),
    ('<origin xyz="0.3 0 0" rpy="0 0 0"/>', '<origin xyz="0.3 0.05 0" rpy="0 0 0"/>', "x-z plane"),
    ('<origin xyz="0.3 0 0" rpy="0 0 0"/>', '<origin xyz="0.3 0 0" rpy="0.2 0 0"/>', "x-z plane"),
])
def test_non_planar_or_unphysical_urdf_is_refused_at_load(old, new, needle):
    """A URDF that loads in Pinocchio but is not the planar chain the API promises (or has
    unphysical bodies) is refused with the reason, naming the joint or body."""
    with pytest.raises(ps.ModelError, match=needle):
        ps.model_from_urdf_string(_broken("rigid", old, new), "broken")
