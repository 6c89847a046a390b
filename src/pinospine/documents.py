"""Gait documents (``pinospine.gait/1``, docs/conventions.md §4): reading them back, and
validating every field before anything (figures, playback, report, re-checks) uses one.

:func:`validate_document` checks the whole document against the schema — types, array
lengths per the model's coordinates, finite values where a complete stride needs them, phase
and transition labels in cycle order, the formulation — and refuses with the path of the
offending field (``phases[1].q0: expected 7 finite numbers ...``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .coordinates import COORDINATES, JOINTS
from .cycle import PHASE_KIND, PHASE_LABELS, TRANSITION_FOOT, TRANSITION_LABELS
from .errors import PinospineError
from .formulation import formulation as make_formulation
from .records import SCHEMA, GaitResult

_ARRAYS = ("q0", "qd0", "q1", "qd1", "q", "qd_before", "qd_after")


class _Bad(Exception):
    def __init__(self, path: str, what: str):
        super().__init__(f"{path}: {what}")


def _number(v, path: str, *, positive: bool = False, finite: bool = True, nullable: bool = False) -> None:
    if v is None and nullable:
        return
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise _Bad(path, f"expected a number, got {v!r}")
    if finite and not math.isfinite(v):
        raise _Bad(path, f"expected a finite number, got {v!r}")
    if positive and not v > 0:
        raise _Bad(path, f"expected a positive number, got {v!r}")


def _vector(v, n: int, path: str, finite: bool) -> None:
    if not isinstance(v, list) or len(v) != n:
        got = f"{len(v)} values" if isinstance(v, list) else repr(type(v).__name__)
        raise _Bad(path, f"expected {n} {'finite ' if finite else ''}numbers, got {got}")
    for i, x in enumerate(v):
        if x is None and not finite:
            continue
        _number(x, f"{path}[{i}]", finite=finite)


def _labels(items, order: tuple[str, ...], path: str, complete: bool) -> None:
    if not isinstance(items, list) or not all(isinstance(p, dict) for p in items):
        raise _Bad(path, "expected a list of objects")
    labels = [p.get("label") for p in items]
    if complete and labels != list(order):
        raise _Bad(path, f"expected the labels {list(order)} in cycle order, got {labels}")
    if any(lab not in order for lab in labels) or labels != sorted(labels, key=order.index):
        raise _Bad(path, f"labels must be among {list(order)} in cycle order, got {labels}")


def validate_document(data) -> None:
    """Refuse (``PinospineError`` naming the field) a document that is not a well-formed
    ``pinospine.gait/1`` gait."""
    try:
        _validate(data)
    except _Bad as exc:
        raise PinospineError(f"gait document: {exc}") from None


def _validate(d) -> None:
    if not isinstance(d, dict):
        raise _Bad("(document)", f"expected a JSON object, got {type(d).__name__}")
    if d.get("schema") != SCHEMA:
        raise _Bad("schema", f"expected {SCHEMA!r}, got {d.get('schema')!r}")
    for key in ("model", "kind", "coordinates", "joints", "speed", "stride_frequency", "decision", "feasible",
                "violations", "phases", "transitions", "total_work", "cost_of_transport"):
        if key not in d:
            raise _Bad(key, "missing")
    if not isinstance(d["model"], str):
        raise _Bad("model", f"expected a name, got {d['model']!r}")
    kind = d["kind"]
    if kind not in COORDINATES:
        raise _Bad("kind", f"expected 'rigid' or 'articulated', got {kind!r}")
    if d["coordinates"] != list(COORDINATES[kind]):
        raise _Bad("coordinates", f"expected {list(COORDINATES[kind])} for the {kind} model, got {d['coordinates']!r}")
    if d["joints"] != list(JOINTS[kind]):
        raise _Bad("joints", f"expected {list(JOINTS[kind])} for the {kind} model, got {d['joints']!r}")
    n = len(COORDINATES[kind])
    _number(d["speed"], "speed", positive=True)
    _number(d["stride_frequency"], "stride_frequency", positive=True)
    if "stride_length" in d:
        _number(d["stride_length"], "stride_length", positive=True)
        if abs(d["stride_length"] - d["speed"] / d["stride_frequency"]) > 1e-9 * d["stride_length"]:
            raise _Bad("stride_length", f"expected speed / stride_frequency = {d['speed'] / d['stride_frequency']!r},"
                                        f" got {d['stride_length']!r}")
    if not isinstance(d["feasible"], bool):
        raise _Bad("feasible", f"expected true or false, got {d['feasible']!r}")
    complete = d.get("complete", d["feasible"])
    if not isinstance(complete, bool):
        raise _Bad("complete", f"expected true or false, got {complete!r}")
    if d["feasible"] and not complete:
        raise _Bad("feasible", "a feasible gait must be complete")
    k = n - 2
    sizes = {5 * k + 1 + extra for extra in (0, 2, 3, 5)}
    if not isinstance(d["decision"], list) or len(d["decision"]) not in sizes:
        raise _Bad("decision", f"expected one of {sorted(sizes)} numbers for the {kind} model")
    _vector(d["decision"], len(d["decision"]), "decision", finite=True)
    if "formulation" in d:
        try:
            make_formulation(d["formulation"])
        except PinospineError as exc:
            raise _Bad("formulation", str(exc)) from None
    if not isinstance(d["violations"], list):
        raise _Bad("violations", "expected a list")
    for i, v in enumerate(d["violations"]):
        if not isinstance(v, dict) or not isinstance(v.get("name"), str) or not isinstance(v.get("where"), str):
            raise _Bad(f"violations[{i}]", "expected {name, where, value, bound}")
        _number(v.get("value"), f"violations[{i}].value", finite=False, nullable=True)
        _number(v.get("bound"), f"violations[{i}].bound", finite=False, nullable=True)
    if d["feasible"] and d["violations"]:
        raise _Bad("feasible", "a feasible gait has no violations")
    _labels(d["phases"], PHASE_LABELS, "phases", complete)
    for i, p in enumerate(d["phases"]):
        at = f"phases[{i}]"
        if p.get("kind") != PHASE_KIND[p["label"]]:
            raise _Bad(f"{at}.kind", f"expected {PHASE_KIND[p['label']]!r} for phase {p['label']}, "
                                     f"got {p.get('kind')!r}")
        _number(p.get("duration"), f"{at}.duration", positive=True)
        if not isinstance(p.get("torques"), dict):
            raise _Bad(f"{at}.torques", "expected {joint: N*m}")
        for j, g in p["torques"].items():
            if j not in JOINTS[kind]:
                raise _Bad(f"{at}.torques", f"unknown joint {j!r}")
            _number(g, f"{at}.torques.{j}")
        for key in ("q0", "qd0", "q1", "qd1"):
            _vector(p.get(key), n, f"{at}.{key}", finite=complete)
        tr = p.get("trajectory")
        if tr is not None:
            t = tr.get("t") if isinstance(tr, dict) else None
            if not isinstance(t, list) or not t:
                raise _Bad(f"{at}.trajectory.t", "expected a list of times")
            for key in ("q", "qd"):
                rows = tr.get(key)
                if not isinstance(rows, list) or len(rows) != len(t):
                    raise _Bad(f"{at}.trajectory.{key}", f"expected {len(t)} rows")
                for r, row in enumerate(rows):
                    _vector(row, n, f"{at}.trajectory.{key}[{r}]", finite=complete)
    _labels(d["transitions"], TRANSITION_LABELS, "transitions", complete)
    for i, t in enumerate(d["transitions"]):
        at = f"transitions[{i}]"
        lab = t["label"]
        if t.get("foot") != TRANSITION_FOOT[lab]:
            raise _Bad(f"{at}.foot", f"expected {TRANSITION_FOOT[lab]!r} at {lab}, got {t.get('foot')!r}")
        for key in ("q", "qd_before", "qd_after"):
            _vector(t.get(key), n, f"{at}.{key}", finite=True)
        imp = t.get("impulses")
        if not isinstance(imp, dict) or not isinstance(imp.get("joints"), dict) \
                or sorted(imp["joints"]) != sorted(JOINTS[kind]):
            raise _Bad(f"{at}.impulses.joints", f"expected one impulse per joint {list(JOINTS[kind])}")
        for j, g in imp["joints"].items():
            _number(g, f"{at}.impulses.joints.{j}")
        if TRANSITION_FOOT[lab] is None:
            if imp.get("force") is not None or imp.get("ankle") is not None:
                raise _Bad(f"{at}.impulses", "mid-flight has no foot force or ankle impulse")
        else:
            _vector(imp.get("force"), 2, f"{at}.impulses.force", finite=True)
            _number(imp.get("ankle"), f"{at}.impulses.ankle")
        _number(t.get("kinetic_energy_change"), f"{at}.kinetic_energy_change")
    for key in ("total_work", "cost_of_transport", "selection_objective"):
        if key in d:
            _number(d[key], key, finite=complete, nullable=not complete)


@dataclass(frozen=True, eq=False)
class LoadedGait:
    """A gait read back from its JSON document (:func:`load_gait`): the document as ``data``
    and its arrays as numpy arrays under ``phases`` / ``transitions`` (keyed by label)."""

    data: dict
    phases: dict[str, dict]
    transitions: dict[str, dict]

    def __getattr__(self, name):
        try:
            return self.data[name]
        except KeyError as exc:
            raise AttributeError(name) from exc


def gait_document(gait) -> dict:
    """The validated JSON document (with trajectories) of a GaitResult, a LoadedGait, a dict or
    a path."""
    if isinstance(gait, GaitResult):
        return gait.to_dict(trajectories=True)
    if isinstance(gait, LoadedGait):
        return gait.data
    if isinstance(gait, dict):
        validate_document(gait)
        return gait
    return load_gait(gait).data


def load_gait(source: str | Path | dict) -> LoadedGait:
    """Read a gait JSON document (path, JSON text or dict) written by :meth:`GaitResult.to_json`,
    validated (:func:`validate_document`: a malformed one is refused naming the field)."""
    if isinstance(source, dict):
        data = source
    else:
        text = None
        if isinstance(source, Path) or (isinstance(source, str) and not source.lstrip().startswith("{")):
            try:
                text = Path(source).read_text()
            except OSError as exc:
                raise PinospineError(f"source: cannot read gait file {str(source)!r}: {exc.strerror or exc}") from exc
        else:
            text = source
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise PinospineError(f"source: not a JSON gait document ({exc})") from exc
    validate_document(data)
    phases = {p["label"]: {k: (np.asarray(v, dtype=float) if k in _ARRAYS else v) for k, v in p.items()}
              for p in data["phases"]}
    transitions = {t["label"]: {k: (np.asarray(v, dtype=float) if k in _ARRAYS else v) for k, v in t.items()}
                   for t in data["transitions"]}
    return LoadedGait(data, phases, transitions)


__all__ = ["LoadedGait", "gait_document", "load_gait", "validate_document"]
