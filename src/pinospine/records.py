"""The result records of a stride and their JSON documents (CONVENTIONS §4).

:class:`GaitResult` (with its :class:`PhaseResult`, :class:`TransitionResult` and
:class:`Violation` parts) is what :func:`pinospine.evaluate_gait` returns; it serialises to the
``pinospine.gait/1`` document that :func:`pinospine.documents.load_gait` reads back.
Records are immutable; arrays are thesis coordinates in SI units.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._records import quick_init
from .constraints import excess
from .cycle import PHASE_LABELS, TRANSITION_LABELS
from .errors import PinospineError
from .fixed_points import FixedPoint
from .formulation import LEGACY, Formulation
from .models import QuadrupedModel, TransitionImpulses, load_model
from .phases import Trajectory

SCHEMA = "pinospine.gait/1"
NON_PHYSICAL_NOTICE = ("NON-PHYSICAL: evaluated with the dissertation's torque mapping (Appendix B, DgsT): the stance "
                       "hip torques and transition hip impulses also act on the torso angle, a moment the ground "
                       "never supplies")

@quick_init
@dataclass(frozen=True)
class Violation:
    """A constraint a gait does not meet: ``value`` against ``bound`` at ``where``."""

    name: str
    where: str
    value: float
    bound: float

    def to_dict(self) -> dict:
        return {"name": self.name, "where": self.where, "value": _num(self.value), "bound": _num(self.bound)}


@quick_init
@dataclass(frozen=True, eq=False)
class PhaseResult:
    """One phase of the stride (thesis coordinates)."""

    label: str
    kind: str
    duration: float
    torques: dict[str, float]
    q0: np.ndarray
    qd0: np.ndarray
    q1: np.ndarray
    qd1: np.ndarray
    fixed_point: FixedPoint | None = None
    trajectory: Trajectory | None = None


class _EnergyChangeByBody(Mapping):
    """``{body: (translational, rotational)}`` kinetic-energy change (J) of one jump at thesis
    configuration ``q`` from velocity ``qd_b`` to ``qd_a``, computed on first access (a search
    reads only the total, ``kinetic_energy_change``; the two parts of every body sum to it to
    rounding)."""

    def __init__(self, model: QuadrupedModel, q: np.ndarray, qd_b: np.ndarray, qd_a: np.ndarray):
        self._model, self._state, self._value = model, (q, qd_b, qd_a), None

    def _get(self) -> dict[str, tuple[float, float]]:
        if self._value is None:
            m = self._model
            q, qd_b, qd_a = (m._P @ x for x in self._state)
            b = m._energy_by_body(q, qd_b)
            a = m._energy_by_body(q, qd_a)
            self._value = {k: (a[k][0] - b[k][0], a[k][1] - b[k][1]) for k in b}
            self._model = self._state = None
        return self._value

    def __getitem__(self, key):
        return self._get()[key]

    def __iter__(self):
        return iter(self._get())

    def __len__(self) -> int:
        return len(self._get())

    def __repr__(self) -> str:
        return repr(self._get())

    def __getstate__(self) -> dict:  # pickles as its values (not the model)
        return {"_value": self._get(), "_model": None, "_state": None}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)


@quick_init
@dataclass(frozen=True, eq=False)
class TransitionResult:
    """One impulsive transition.

    ``energy_by_body`` is ``{body: (translational, rotational)}``, the kinetic-energy change (J)
    of each body across the jump (a mapping computed on first access); its parts sum to
    ``kinetic_energy_change``.
    """

    label: str
    foot: str | None
    q: np.ndarray
    qd_before: np.ndarray
    qd_after: np.ndarray
    impulses: TransitionImpulses
    kinetic_energy_change: float
    energy_by_body: Mapping[str, tuple[float, float]]
    work_by_joint: dict[str, float]


@quick_init
@dataclass(frozen=True, eq=False)
class GaitResult:
    """A complete (or, with reasons, incomplete) stride and everything measured on it.

    ``feasible`` is True only for a complete stride with no violation. ``phases`` and
    ``transitions`` are dicts keyed by their labels, in cycle order. ``formulation`` is the
    :class:`~pinospine.formulation.Formulation` it was evaluated under.
    """

    model: str
    kind: str
    coordinates: tuple[str, ...]
    joints: tuple[str, ...]
    speed: float
    stride_frequency: float
    decision: np.ndarray
    active_torques: dict[str, float]
    complete: bool
    violations: list[Violation]
    phases: dict[str, PhaseResult]
    transitions: dict[str, TransitionResult]
    total_work: float
    cost_of_transport: float
    selection_objective: float
    metrics: dict = field(default_factory=dict)
    formulation: Formulation = LEGACY  # the modelling choices it was evaluated under
    # every constraint check made (pinospine.constraints.Check), satisfied or not; not in the JSON
    constraint_values: tuple = ()
    # evaluate_gait(..., gradients=True): derivatives by the decision vector
    # (pinospine.stride_gradients.stride_gradients); None otherwise; not in the JSON
    gradients: dict | None = None

    @property
    def stride_length(self) -> float:
        return self.speed / self.stride_frequency

    @property
    def feasible(self) -> bool:
        return self.complete and not self.violations

    @property
    def violation_measure(self) -> float:
        """Sum of the normalised constraint excesses (0 when feasible); ranks infeasible gaits."""
        return float(sum(excess(v.name, v.value, v.bound) for v in self.violations))

    def energy_profile(self) -> dict[str, np.ndarray]:
        """Kinetic, potential and total energy (J) through the stride on the trajectory samples:
        ``{"t": s from the apex, "kinetic", "potential", "total", "phase": label per sample}``."""
        m = load_model(self.model) if self.model in ("rigid", "articulated") else None
        if m is None or not self.complete:
            raise PinospineError("energy_profile needs a complete stride of a built-in model")
        t, ke, pe, lab = [], [], [], []
        t0 = 0.0
        for label, p in self.phases.items():
            tr = p.trajectory
            t.append(t0 + tr.t)
            ke.append([m.kinetic_energy(q, qd) for q, qd in zip(tr.q, tr.qd, strict=True)])
            pe.append([m.potential_energy(q) for q in tr.q])
            lab += [label] * len(tr.t)
            t0 += p.duration
        ke_a, pe_a = np.concatenate(ke), np.concatenate(pe)
        return {"t": np.concatenate(t), "kinetic": ke_a, "potential": pe_a, "total": ke_a + pe_a,
                "phase": np.array(lab)}

    def to_dict(self, trajectories: bool = True) -> dict:
        """The JSON document of CONVENTIONS §4 (plus ``metrics`` and, optionally, trajectories)."""
        phases = []
        for label in PHASE_LABELS:
            p = self.phases.get(label)
            if p is None:
                continue
            item = {"label": label, "kind": p.kind, "duration": p.duration, "torques": dict(p.torques),
                    "q0": _list(p.q0), "qd0": _list(p.qd0), "q1": _list(p.q1), "qd1": _list(p.qd1)}
            if p.fixed_point is not None:
                item["fixed_point"] = {"converged": p.fixed_point.converged, "residual": _num(p.fixed_point.residual),
                                       "iterations": p.fixed_point.iterations, "source": p.fixed_point.source,
                                       "reason": p.fixed_point.reason}
            if trajectories and p.trajectory is not None:
                tr = p.trajectory
                item["trajectory"] = {"t": _list(tr.t), "q": tr.q.tolist(), "qd": tr.qd.tolist(),
                                      "ground_force": None if tr.ground_force is None else tr.ground_force.tolist()}
            phases.append(item)
        transitions = []
        for label in TRANSITION_LABELS:
            t = self.transitions.get(label)
            if t is None:
                continue
            imp = t.impulses
            transitions.append({
                "label": label, "foot": t.foot, "q": _list(t.q), "qd_before": _list(t.qd_before),
                "qd_after": _list(t.qd_after),
                "impulses": {"joints": dict(imp.joints), "force": None if imp.force is None else _list(imp.force),
                             "ankle": imp.ankle},
                "kinetic_energy_change": t.kinetic_energy_change,
                "energy_by_body": {b: {"translational": e[0], "rotational": e[1]} for b, e in t.energy_by_body.items()},
                "work_by_joint": dict(t.work_by_joint),
            })
        return {
            "schema": SCHEMA, "model": self.model, "kind": self.kind, "coordinates": list(self.coordinates),
            "joints": list(self.joints), "speed": self.speed, "stride_frequency": self.stride_frequency,
            "stride_length": self.stride_length, "decision": _list(self.decision),
            "formulation": self.formulation.to_dict(), "physical": self.formulation.physical,
            **({} if self.formulation.physical else {"notice": NON_PHYSICAL_NOTICE}),
            "active_torques": dict(self.active_torques), "feasible": self.feasible, "complete": self.complete,
            "violations": [v.to_dict() for v in self.violations], "phases": phases, "transitions": transitions,
            "total_work": _num(self.total_work), "cost_of_transport": _num(self.cost_of_transport),
            "selection_objective": _num(self.selection_objective), "metrics": _jsonable(self.metrics),
        }

    def to_json(self, path: str | Path | None = None, trajectories: bool = True) -> str:
        """Serialise (CONVENTIONS §4); write to ``path`` when given. Returns the JSON text."""
        text = json.dumps(self.to_dict(trajectories), indent=1, allow_nan=True)
        if path is not None:
            p = Path(path)
            tmp = p.with_name(p.name + ".tmp")
            tmp.write_text(text)
            tmp.replace(p)
        return text


# ------------------------------------------------------------------------------ helpers
def _num(x):
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else (None if math.isnan(x) else x)


def _list(a) -> list[float]:
    return [float(v) for v in np.asarray(a).ravel()]


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.floating | float):
        return _num(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj
