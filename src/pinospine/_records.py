"""Faster construction of the package's immutable result records.

A ``@dataclass(frozen=True)`` class gets an ``__init__`` that stores each field with its own
``object.__setattr__`` call (frozen classes forbid plain assignment). For the result records a
gait evaluation builds by the dozen (fixed points, trajectories, phases, transitions, impulses:
~26 per evaluation, 5-16 fields each) that costs ~1.2-1.6 us a record more than a plain class
(measured: a 16-field ``FixedPoint`` 1.85 us, a 12-field plain dataclass 0.26 us), a few per cent
of a warm evaluation. :func:`quick_init` replaces the generated ``__init__`` by one with the same
signature that fills the instance ``__dict__`` in one update; instances stay frozen (their
``__setattr__`` and ``__delattr__`` still raise), compare, hash, repr and pickle as before.
"""

from __future__ import annotations

from dataclasses import MISSING, fields, is_dataclass


def quick_init(cls):
    """Class decorator, applied above ``@dataclass(frozen=True, ...)``: the same ``__init__``
    (positional or keyword arguments, defaults, default factories), one ``__dict__`` update.

    Only for plain frozen dataclasses: no ``__post_init__``, ``InitVar``, ``init=False`` fields,
    keyword-only fields or ``__slots__`` (checked).
    """
    if not is_dataclass(cls) or not cls.__dataclass_params__.frozen:
        raise TypeError(f"quick_init: {cls.__name__} is not a frozen dataclass")
    if hasattr(cls, "__post_init__") or "__slots__" in cls.__dict__:
        raise TypeError(f"quick_init: {cls.__name__} has __post_init__ or __slots__")
    ns: dict = {"MISSING": MISSING}
    params, prologue, items = [], [], []
    for f in fields(cls):
        if not f.init or f.kw_only:
            raise TypeError(f"quick_init: field {f.name} of {cls.__name__} is init=False or keyword-only")
        if f.default is not MISSING:
            ns[f"_d_{f.name}"] = f.default
            params.append(f"{f.name}=_d_{f.name}")
        elif f.default_factory is not MISSING:
            ns[f"_f_{f.name}"] = f.default_factory
            params.append(f"{f.name}=MISSING")
            prologue.append(f"    if {f.name} is MISSING:\n        {f.name} = _f_{f.name}()\n")
        else:
            params.append(f.name)
        items.append(f"{f.name!r}: {f.name}")
    src = (f"def __init__(self, {', '.join(params)}):\n" + "".join(prologue)
           + f"    self.__dict__.update({{{', '.join(items)}}})\n")
    exec(src, ns)  # noqa: S102 -- generated from the class's own field names, as dataclasses does
    init = ns["__init__"]
    init.__qualname__ = f"{cls.__qualname__}.__init__"
    init.__doc__ = cls.__init__.__doc__
    cls.__init__ = init
    return cls
