"""quick_init: the result records keep the dataclass constructor's behaviour (signature, defaults,
factories, immutability, equality, pickling) with a cheaper __init__."""

from __future__ import annotations

import dataclasses
import inspect
import pickle

import numpy as np
import pytest

from pinospine._records import quick_init
from pinospine.fixed_points import FixedPoint
from pinospine.gait import GaitResult, PhaseResult, TransitionResult, Violation
from pinospine.models import TransitionImpulses
from pinospine.phases import Trajectory


@quick_init
@dataclasses.dataclass(frozen=True)
class _Point:
    x: float
    y: float = 2.0
    tags: list = dataclasses.field(default_factory=list)


def test_constructor_behaviour():
    a, b = _Point(1.0), _Point(1.0)
    assert (a.x, a.y, a.tags) == (1.0, 2.0, [])
    assert a.tags is not b.tags  # a fresh default per instance
    assert _Point(1.0, y=3.0, tags=[1]) == _Point(x=1.0, y=3.0, tags=[1])
    assert hash(_Point(1.0, 3.0, None)) == hash(_Point(1.0, 3.0, None))
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.x = 5.0
    with pytest.raises(TypeError):
        _Point()  # x is required
    with pytest.raises(TypeError):
        _Point(1.0, 2.0, [], 4)
    assert pickle.loads(pickle.dumps(_Point(1.0, 4.0))) == _Point(1.0, 4.0)
    assert dataclasses.replace(a, y=7.0) == _Point(1.0, 7.0)


@pytest.mark.parametrize("cls", [FixedPoint, Trajectory, PhaseResult, TransitionResult, GaitResult, Violation,
                                 TransitionImpulses])
def test_records_keep_their_signature(cls):
    """The replaced __init__ takes the fields in order with the dataclass defaults."""
    params = list(inspect.signature(cls.__init__).parameters.values())[1:]
    fs = dataclasses.fields(cls)
    assert [p.name for p in params] == [f.name for f in fs]
    for p, f in zip(params, fs, strict=True):
        if f.default is not dataclasses.MISSING:
            assert p.default is f.default or p.default == f.default


def test_refuses_what_it_cannot_reproduce():
    @dataclasses.dataclass
    class Plain:
        x: int

    with pytest.raises(TypeError, match="frozen"):
        quick_init(Plain)

    @dataclasses.dataclass(frozen=True)
    class Post:
        x: int

        def __post_init__(self):
            pass

    with pytest.raises(TypeError, match="__post_init__"):
        quick_init(Post)


def test_fixed_point_record_is_frozen_and_pickles():
    v = np.arange(3.0)
    fp = FixedPoint("flight", True, v, v, v, 0.0, 1, "", "table", 0.1)
    assert fp.attempts == [] and fp.shots == 0 and fp.jacobian is None and fp.grid_states is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        fp.converged = False
    back = pickle.loads(pickle.dumps(fp))
    np.testing.assert_array_equal(back.qd0, v)
    assert back.source == "table"
