"""The benchmark problems: reference gaits, their phases' fixed-point problems, the kernels.

Everything is derived from ``evaluate_gait`` at the reference points (rigid 7.5 m/s and
1.5 /s, articulated 7.5 m/s and 3.0 /s, ``x = default_seed(m, speed, sf)``), evaluated once
with the pure-Python kernel. The per-phase-kind problems are the stride's gathered flight
``3`` (flight), front stance ``2`` and rear stance ``4`` (with the default stance torques),
so every row works on a realistic phase; the gait rows use all five phases ``1b 2 3 4 1a``.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field

import numpy as np

import pinospine as ps
from pinospine.fixed_point_table import FixedPointTable
from pinospine.phases import FOOT_OF, engine, make_kernel, n_steps_for

REFERENCE_POINTS = {"rigid": (7.5, 1.5), "articulated": (7.5, 3.0)}
KIND_LABEL = {"flight": "3", "front_stance": "2", "rear_stance": "4"}
NEXT = {"1b": "2", "2": "3", "3": "4", "4": "1a", "1a": "1b"}
PHASE_ORDER = ("flight", "front_stance", "rear_stance")
NEAR_DELTA = 0.01  # rad


@dataclass(eq=False)
class Problem:
    """One phase of the reference stride as a fixed-point problem (thesis coordinates) plus the
    same phase in its system's own coordinates for direct kernel shots.

    Attributes
    ----------
    label, kind : str
        Stride phase label (``1b``, ``2``, ...) and phase kind (``flight``, ...).
    q_start, q_end : ndarray
        Waypoint configurations the phase connects.
    duration : float
    torques : dict
        Constant joint torques of the phase.
    qd0 : ndarray
        Our converged fixed-point velocity (thesis), the initial state of simulations.
    n_steps : int
        Default shooting steps of the phase.
    sys_q0, sys_v0, tau : ndarray
        Initial state and constant torque in the system's coordinates (flight model or stance tree).
    near : Problem or None
        A neighbouring problem: every end angle + ``NEAR_DELTA`` rad (in stance the end base is
        moved so the stance foot stays on its ground point), as a search's next table hit would be.
    near_qd0 : ndarray or None
        Our fixed-point velocity of ``near`` (the warm start of the ``fp_near`` rows).
    """

    label: str
    kind: str
    q_start: np.ndarray
    q_end: np.ndarray
    duration: float
    torques: dict
    qd0: np.ndarray
    n_steps: int
    sys_q0: np.ndarray
    sys_v0: np.ndarray
    tau: np.ndarray
    near: Problem | None = None
    near_qd0: np.ndarray | None = None


@dataclass(eq=False)
class Reference:
    """A model's reference point, its evaluated gait and the problems derived from it."""

    model: ps.QuadrupedModel
    speed: float
    stride_frequency: float
    x: np.ndarray
    gait: ps.GaitResult
    problems: dict[str, Problem] = field(default_factory=dict)

    def by_kind(self, kind: str) -> Problem:
        return self.problems[KIND_LABEL[kind]]

    @property
    def stride_length(self) -> float:
        return self.speed / self.stride_frequency


def reference(name: str) -> Reference:
    """Evaluate the reference gait of model ``name`` (Python kernel, in-memory table)."""
    m = ps.load_model(name)
    speed, sf = REFERENCE_POINTS[name]
    x = ps.default_seed(m, speed, sf)
    eng = engine(m)
    with use_kernel(m, kernel_for(m, "python")):
        g = ps.evaluate_gait(m, speed, sf, x, table=FixedPointTable(None))
    if not g.complete:
        raise RuntimeError(f"the reference gait of {name} is incomplete: {[v.name for v in g.violations]}")
    ref = Reference(m, speed, sf, x, g)
    shift = np.zeros(m.n)
    shift[0] = ref.stride_length
    for label, p in g.phases.items():
        q_end = g.phases[NEXT[label]].q0 + (shift if label == "1a" else 0.0)
        if p.kind == "flight":
            q0s, v0s = m.cmap.to_pin(p.q0), m.cmap.to_pin(p.qd0)
        else:
            q0s, v0s = eng.stance[FOOT_OF[p.kind]].to_tree(p.q0, p.qd0)
        ref.problems[label] = Problem(label, p.kind, p.q0.copy(), np.asarray(q_end, dtype=float).copy(),
                                      p.duration, dict(p.torques), p.qd0.copy(), n_steps_for(p.duration, None, p.kind),
                                      np.asarray(q0s, dtype=float), np.asarray(v0s, dtype=float),
                                      eng.system_torque(p.kind, p.torques))
    with use_kernel(m, kernel_for(m, "python")):
        for prob in ref.problems.values():
            prob.near = _near(m, prob)
            fp = ps.solve_fixed_point(m, prob.kind, prob.near.q_start, prob.near.q_end, prob.duration,
                                      torques=prob.torques, table=False)
            if fp.converged:
                prob.near_qd0 = fp.qd0
    return ref


def _near(m, p: Problem) -> Problem:
    q_end = p.q_end.copy()
    q_end[2:] += NEAR_DELTA
    foot = FOOT_OF[p.kind]
    if foot is not None:
        q_end[:2] += m.feet(p.q_end)[foot] - m.feet(q_end)[foot]
    return Problem(p.label, p.kind, p.q_start, q_end, p.duration, p.torques, p.qd0, p.n_steps, p.sys_q0,
                   p.sys_v0, p.tau)


# ------------------------------------------------------------------------------ kernels
_KERNELS: dict[tuple[int, str], object] = {}


def systems_of(m) -> dict:
    """The ``{system: pinocchio.Model}`` dict a kernel is built on (as ``PhaseEngine`` builds it)."""
    eng = engine(m)
    return {"flight": m.pin_model, "front_stance": eng.stance["front"].model,
            "rear_stance": eng.stance["rear"].model}


def kernel_for(m, choice: str):
    """A kernel of kind ``choice`` (``python`` or ``compiled``) for model ``m`` (cached).

    Raises whatever :func:`pinospine.phases.make_kernel` raises when ``choice`` is unavailable.
    """
    key = (id(m), choice)
    if key not in _KERNELS:
        _KERNELS[key] = make_kernel(systems_of(m), engine(m).method, choice)
    return _KERNELS[key]


def available_kernels(m) -> tuple[list[str], dict[str, str]]:
    """``(names, unavailable)``: kernels that can be built for ``m`` and, for the others, why not."""
    names = ["python"]
    why: dict[str, str] = {}
    try:
        kernel_for(m, "compiled")
    except Exception as exc:  # ImportError wrapped in PinospineError, or a failing build
        why["compiled"] = f"{type(exc).__name__}: {exc}"
    else:
        names.append("compiled")
    return names, why


@contextlib.contextmanager
def use_kernel(m, kernel):
    """Temporarily make ``kernel`` the one every phase function of ``m`` uses."""
    eng = engine(m)
    old = eng.kernel
    eng.kernel = kernel
    try:
        yield kernel
    finally:
        eng.kernel = old


def kernel_calls(m) -> int:
    """``kernel.calls`` of the kernel ``m``'s phase functions currently use."""
    return int(getattr(engine(m).kernel, "calls", 0))
