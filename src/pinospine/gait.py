"""One cyclic bounding stride from a decision vector: five phases, five impulsive
transitions, constraints, energetics and cost of transport (docs/formulation.md).

Cycle (CONVENTIONS §3, :mod:`pinospine.cycle`): ``1b`` descending extended flight -> ``1b2``
front touchdown -> ``2`` front stance -> ``23`` front lift-off -> ``3`` gathered flight ->
``34`` rear touchdown -> ``4`` rear stance -> ``41a`` rear lift-off -> ``1a`` ascending
extended flight -> ``1a1b`` mid-flight.

Closure (formulation notes, adopted): the centre of mass is at the apex ``(0, h)`` with zero
vertical velocity at the start of 1b and at ``(SL, h)`` at the end of 1a; every phase lasts the
time its centre of mass needs to advance at the mean speed, so the durations add up to
exactly ``1/SF``; 1b fixes ``h``, 1a fixes the rear foot plant (:mod:`pinospine.geometry`).
The angular momentum about the centre of mass must agree on both sides of 1a1b (joint
impulses cannot change it): with ``closure="solve"`` (default) the whole-body pitch at the
apex is solved so that it does (the decision vector's apex pitch is the starting guess, the
solved value is reported), with ``closure="constraint"`` the mismatch is a constraint (0.01 %,
§3.2.4) (:mod:`pinospine.closure`).

This module is the public entry point; the evaluation itself is
:class:`pinospine.stride.StrideProblem`, the records :mod:`pinospine.records`.
"""

from __future__ import annotations

import numpy as np

from . import _checks
from .cycle import PHASE_KIND, PHASE_LABELS, TRANSITION_FOOT, TRANSITION_LABELS
from .decision import default_torques, split, torque_limit
from .documents import LoadedGait, gait_document, load_gait
from .energetics import selection_objective
from .errors import PinospineError
from .fixed_point_table import FixedPointTable, default_table
from .formulation import LEGACY, Formulation
from .formulation import formulation as make_formulation
from .geometry import StrideGeometry, stride_geometry
from .models import load_model, model_for
from .records import SCHEMA, GaitResult, PhaseResult, TransitionResult, Violation
from .stride import StrideProblem


def evaluate_gait(model, speed: float, stride_frequency: float, x, active_torques=None, *,
                  closure: str = "solve", table: FixedPointTable | None | bool = None,
                  samples_per_step: int = 2, force_limit: float | None = None, formulation=None,
                  timing: str | None = None, torque_mapping: str | None = None,
                  joint_limits: bool | None = None, cost: str | None = None, gradients: bool = False,
                  min_stance: float | None = None) -> GaitResult:
    """Evaluate one stride of the bound from a decision vector.

    Parameters
    ----------
    model : QuadrupedModel or str
    speed : float
        Mean forward speed v (m/s).
    stride_frequency : float
        SF (1/s); the stride length is ``v / SF`` and the period ``1 / SF``.
    x : array_like
        Decision vector (:func:`pinospine.decision_names` with the same ``timing``): 26
        (rigid) or 31 (articulated) values, 3 more with free timing, and 2 more with the
        stance torques.
    active_torques : dict, optional
        ``{"hip_rear": G4, "hip_front": G2}`` constant stance torques (N*m, |G| <= 60); default
        -60 and -45 N*m (§3.1.9, propulsive; for a derived robot model scaled by ``M g L``,
        :func:`pinospine.decision.default_torques`). Ignored when ``x`` carries the torques.
    closure : {"solve", "constraint"}
        How the mid-flight angular momentum is closed (module docstring).
    table : FixedPointTable, None or False
        Fixed-point warm starts (None: the process-wide persistent table).
    samples_per_step : int
        Density of the trajectories on which path constraints are checked.
    force_limit : float, optional
        Enforce the impulse magnitude bound (N*s, §3.1.8.1); by default only reported.
    formulation : Formulation, dict or None
        The modelling choices (:mod:`pinospine.formulation`; default: free timing, physical
        torque mapping, joint limits, no force limit). ``timing``, ``torque_mapping``,
        ``joint_limits``, ``force_limit``, ``cost`` and ``min_stance``, when given, replace its fields.
    timing : {"free", "mean_speed"}, optional
    torque_mapping : {"physical", "dissertation"}, optional
    joint_limits : bool, optional
    min_stance : float, optional
        Each stance lasts at least this long (s; check ``stance_duration``); by default only
        the 1 ms floor of every phase.
    gradients : bool
        Also the exact derivatives by ``x`` of the cost of transport, SM, the work measures and
        every constraint check (``GaitResult.gradients``, :func:`pinospine.stride_gradients.stride_gradients`;
        docs/numerics.md "Gradients of the stride"); a stride that does not complete has none (None).

    Returns
    -------
    GaitResult
        Infeasible gaits come back with their violations; only malformed input raises.
    """
    m = load_model(model)
    speed = _checks.positive("speed", speed)
    sf = _checks.positive("stride_frequency", stride_frequency)
    closure = _checks.choice("closure", closure, ("solve", "constraint"))
    if not isinstance(gradients, bool):  # checked before any work
        raise PinospineError(f"gradients must be True or False, got {gradients!r}")
    form = make_formulation(formulation, timing=timing, torque_mapping=torque_mapping, joint_limits=joint_limits,
                            cost=cost,
                            force_limit=... if force_limit is None else force_limit,
                            min_stance=... if min_stance is None else min_stance)
    m = model_for(m, form)
    d = split(m, x, form.timing)
    angles, foot_front, x_torques = d.angles, d.foot_front, d.torques
    torques = default_torques(m)  # DEFAULT_TORQUES (scaled for a derived robot model, docs/robots.md)
    if x_torques is not None:
        torques = x_torques
    elif active_torques is not None:
        torques.update(_checks.torques("active_torques", active_torques, ("hip_rear", "hip_front")))
    limit = torque_limit(m)
    for j, gval in torques.items():
        if abs(gval) > limit + 1e-12:
            raise PinospineError(f"active torque {j} = {gval} N*m is outside the +-{limit:g} N*m bound")
    decision = np.asarray(x, dtype=float).copy()
    if table is None:
        table = default_table()
    elif not isinstance(table, FixedPointTable):
        table = None  # table=False: no warm starts, no memos
    geo = stride_geometry(m, speed, sf, angles, foot_front, d.timing)
    problem = StrideProblem(m, speed, sf, decision, angles, torques, geo, closure=closure, table=table,
                            samples_per_step=samples_per_step, formulation=form, timing=d.timing)
    if geo.violations:
        return problem.incomplete(geo.violations)
    g = problem.evaluate()
    if gradients and g.complete:
        from dataclasses import replace

        from .stride_gradients import stride_gradients

        g = replace(g, gradients=stride_gradients(m, g, closure=closure))
    return g


def document_table(document, model=None) -> FixedPointTable:
    """A fixed-point table holding a stored gait's own phase velocities: each phase's ``qd0``
    under the features (start and end configurations, duration, torques, step count) its
    fixed point is looked up by, at every step size an evaluation of the document may use.

    A fixed point is a root of the phase's end conditions; a search found it from warm starts
    that a fresh evaluation (``table=False``) does not have, and a Newton iteration from the
    straight-line guess may then miss it (measured: a few per cent of stored gaits, more under
    the dissertation's torque mapping). Evaluating the document's decision with this table
    re-finds the same root, and the solve still has to bring the residual under its tolerance.
    The dynamics do not depend on the cost of transport's measure, so the table also serves an
    evaluation of the same decision under another cost (the refinement pass from another
    variant's gaits). ``document``: a path, JSON text, dict or LoadedGait; ``model``: the
    QuadrupedModel to key it by (default: the document's, under its formulation).
    """
    from .fixed_points import table_features
    from .phases import MAX_STEP, engine, n_steps_for
    from .stride import GAIT_FLIGHT_STEP, GAIT_STANCE_STEP

    doc = gait_document(document)
    if model is None:
        form = make_formulation(doc.get("formulation", LEGACY.to_dict()))
        model = model_for(load_model(doc["model"]), form)
    eng = engine(model)
    table = FixedPointTable(None)
    refined = (doc.get("metrics") or {}).get("refined_max_step") or {}
    for p in doc["phases"]:
        kind = p["kind"]
        q0, q1, qd0 = (np.asarray(p[k], dtype=float) for k in ("q0", "q1", "qd0"))
        if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(q1)) and np.all(np.isfinite(qd0))):
            continue
        tau = eng.system_torque(kind, dict(p["torques"]))
        steps = {GAIT_FLIGHT_STEP if kind == "flight" else GAIT_STANCE_STEP, MAX_STEP[kind]}
        if refined.get(p["label"]):
            steps.add(float(refined[p["label"]]))
        for h in steps:
            n = n_steps_for(p["duration"], h, kind)
            table.add(model.name, kind, table_features(kind, q0, q1, p["duration"], tau, n), qd0)
    return table


def reevaluate(document, samples_per_step: int = 4) -> GaitResult:
    """Evaluate a stored gait again from its decision vector, under its recorded formulation,
    with the document's own phase velocities as the fixed points' starting guesses
    (:func:`document_table`): this re-checks the document, it does not copy it.
    ``document``: a path, JSON text, dict or LoadedGait.
    """
    doc = gait_document(document)
    form = make_formulation(doc.get("formulation", LEGACY.to_dict()))
    m = model_for(load_model(doc["model"]), form)
    return evaluate_gait(m, doc["speed"], doc["stride_frequency"], doc["decision"], table=document_table(doc, m),
                         samples_per_step=samples_per_step, formulation=form)


__all__ = ["Formulation", "PHASE_KIND", "PHASE_LABELS", "SCHEMA", "TRANSITION_FOOT", "TRANSITION_LABELS", "GaitResult",
           "LoadedGait", "PhaseResult", "StrideGeometry", "TransitionResult", "Violation", "document_table",
           "evaluate_gait", "gait_document", "load_gait", "reevaluate", "selection_objective", "stride_geometry"]
