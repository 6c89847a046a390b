"""The study's mechanism tables: where each gait's ground impulses are collected and what they cost.

Under the absolute power most of a cheap bound's cost is the ground's: its positive work at the
lift-offs (charged to the legs' actuators) replaces what its negative work at the touchdowns
dissipated (docs/study.md, "Where the absolute power goes"). This module opens that ledger for
stored gaits, transition by transition, with two laws that hold whatever the formulation:

- **Each impulse's price.** While a transition's impulses act, every velocity moves linearly
  from before to after (the impulses are constant over the jump), so the ground's force impulse
  ``P`` does the work ``P . (u_before + u_after) / 2`` on the foot point, ``u`` the foot's
  velocity (world frame, m/s): at a touchdown the foot stops (``u_after = 0``) and the ground
  takes ``P . u_before / 2``; at a lift-off the foot starts from rest and the ground gives
  ``P . u_after / 2``. A newton-second of vertical impulse costs half the foot's vertical
  speed (J per N*s) on the side of the jump where the foot moves. The ankle impulse does the
  rest of the ground's work (:func:`pinospine.energetics.contact_work`).
- **How much impulse a stride needs.** A stride is periodic and its flights feel gravity only,
  so the ground's vertical impulses (the four transitions' and the two stances' integrated
  forces) sum to the weight times the period, ``m g / SF`` (N*s).

A cheaper gait either collects less of that impulse at the costly moments or moves the feet
slower while it is collected. :func:`ledger` measures both on an evaluated gait;
:func:`mechanism_rows` does it for a variant's best gaits and for both backs at stride
frequencies they share (``docs/study/mechanism-<variant>.csv``, ``pinospine study mechanism``).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from .energetics import ankle_power, contact_work, impulse_powers
from .errors import PinospineError

# the stance transitions in cycle order: front touchdown, front lift-off, rear touchdown, rear lift-off
STANCE_TRANSITIONS = ("1b2", "23", "34", "41a")
# the stride frequency (1/s) at which both backs are compared point for point: a long stride that
# both backs' grids share in `common_grid` and its successors (0.9-1.8 and 4.5-6.0 strides/s are
# shared) and at which both have feasible gaits at every speed
SHARED_FREQUENCY = 1.5

MECHANISM_COLUMNS = (
    "model", "speed", "stride_frequency", "selection", "cost_of_transport", "absolute_power_work",
    "ground_dissipated", "ground_charged", "joint_impulse_power", "stance_work", "absolute_power_ankle_work",
    "ankle_abs_work", "foot_push_work", "weight_impulse",
    "vertical_impulse_total", "legs_energy_gained",
    *(f"{lab}_{k}" for lab in STANCE_TRANSITIONS
      for k in ("vertical_impulse", "foot_vertical_speed", "foot_speed", "foot_work", "ankle_work",
                "ground_work", "legs_energy_change", "torso_energy_change")),
    "front_stance_vertical_impulse", "rear_stance_vertical_impulse",
)


def ledger(result, model) -> dict:
    """The ground ledger of one evaluated stride.

    Parameters
    ----------
    result : GaitResult
        A complete stride (:func:`pinospine.evaluate_gait` or :func:`pinospine.gait.reevaluate`).
    model : QuadrupedModel
        The model it was evaluated on, with its formulation's torque mapping
        (:func:`pinospine.gait.model_for`).

    Returns
    -------
    dict
        Per stance transition ``<label>_*``: the ground's vertical impulse (N*s), the foot's
        vertical and total speed on the moving side of the jump (before a touchdown, after a
        lift-off; m/s), the foot force's work ``P . (u_before + u_after) / 2`` (J), the ankle
        impulse's work (J, the rest of the ground's), the ground's work (J) and the kinetic-energy
        changes of the leg segments and of the torso (or torso halves) (J). Per stride: the
        ground's dissipated (negative) and charged
        (positive) work, the joint impulses' absolute power and the stance hip torques' work (J),
        the ankle impulses' absolute work through them and the foot force's positive work, the two
        charged apart by ``cost="absolute_power_ankle"`` (whose total is ``absolute_power_ankle_work``),
        the vertical impulse the stride needs (``m g / SF``) and the one its transitions and
        stances deliver (N*s; stance ``m dvz + m g T`` from the centre of mass's velocity), and
        the energy the legs gain over the transitions (J).
    """
    if not result.complete:
        raise PinospineError("result: a complete stride is needed for its ground ledger")
    mass = model.total_mass
    gravity = float(-model.pin_model.gravity.linear[2])  # m/s^2
    out: dict = {}
    dissipated = charged = joints = legs_gained = ankle_abs = push = 0.0
    total_pz = 0.0
    for lab, t in result.transitions.items():
        joints += float(np.abs(impulse_powers(model, t)).sum())
        legs = sum(a + r for body, (a, r) in t.energy_by_body.items() if "leg" in body)
        torso = sum(a + r for body, (a, r) in t.energy_by_body.items() if "torso" in body)
        legs_gained += max(legs, 0.0)
        if t.foot is None:
            continue
        ground = contact_work(model, t)
        dissipated += max(-ground, 0.0)
        charged += max(ground, 0.0)
        p = np.asarray(t.impulses.force, dtype=float)
        u_b = model.foot_velocity(t.q, t.qd_before, t.foot)
        u_a = model.foot_velocity(t.q, t.qd_after, t.foot)
        moving = u_b if lab in ("1b2", "34") else u_a  # the foot stops at a touchdown, starts at a lift-off
        foot_work = float(p @ (u_b + u_a) / 2.0)
        ankle_abs += abs(ankle_power(model, t))
        push += max(foot_work, 0.0)
        total_pz += float(p[1])
        out.update({f"{lab}_vertical_impulse": float(p[1]), f"{lab}_foot_vertical_speed": float(abs(moving[1])),
                    f"{lab}_foot_speed": float(np.linalg.norm(moving)), f"{lab}_foot_work": foot_work,
                    f"{lab}_ankle_work": ground - foot_work, f"{lab}_ground_work": ground,
                    f"{lab}_legs_energy_change": float(legs), f"{lab}_torso_energy_change": float(torso)})
    for lab, name in (("2", "front"), ("4", "rear")):
        ph = result.phases[lab]
        vz0 = model.com_velocity(ph.q0, ph.qd0)[1]
        vz1 = model.com_velocity(ph.q1, ph.qd1)[1]
        pz = float(mass * (vz1 - vz0) + mass * gravity * ph.duration)
        out[f"{name}_stance_vertical_impulse"] = pz
        total_pz += pz
    ap = float(result.metrics["absolute_power_work"])
    out.update({"cost_of_transport": float(result.cost_of_transport), "absolute_power_work": ap,
                "ground_dissipated": dissipated, "ground_charged": charged, "joint_impulse_power": joints,
                "stance_work": ap - charged - joints, "ankle_abs_work": ankle_abs, "foot_push_work": push,
                "absolute_power_ankle_work": float(result.metrics["absolute_power_ankle_work"]),
                "weight_impulse": mass * gravity / float(result.stride_frequency),
                "vertical_impulse_total": total_pz, "legs_energy_gained": legs_gained})
    return out


def _selected(rows: list[dict]) -> list[tuple[dict, str]]:
    """The stored rows the mechanism table opens: each back's cheapest feasible gait at each
    speed ("best") and both backs at :data:`SHARED_FREQUENCY` where both are feasible ("shared")."""
    feasible = [r for r in rows if r["feasible"] and r["complete"]]
    picked = []
    for sp in sorted({r["speed"] for r in feasible}):
        at = [r for r in feasible if r["speed"] == sp]
        for m in ("rigid", "articulated"):
            mine = [r for r in at if r["model"] == m]
            if mine:
                picked.append((min(mine, key=lambda r: r["cost_of_transport"]), "best"))
        shared = {m: [r for r in at if r["model"] == m and math.isclose(r["stride_frequency"], SHARED_FREQUENCY)]
                  for m in ("rigid", "articulated")}
        if all(shared.values()):
            picked += [(shared["rigid"][0], "shared"), (shared["articulated"][0], "shared")]
    return picked


def mechanism_rows(name: str, root: str | Path = ".") -> list[dict]:
    """:func:`ledger` of variant ``name``'s stored gaits chosen by :func:`_selected`, each gait
    evaluated again from its document (:func:`pinospine.gait.reevaluate`). Reads the variant's
    database, imported from its committed export when missing."""
    from . import load_model
    from .gait import model_for, reevaluate
    from .store import STAGES, ResultStore
    from .study import paths, variant

    v = variant(name)
    p = paths(name, root)
    if not p["db"].exists():
        if not p["export"].exists():
            raise PinospineError(f"variant {name!r} has no stored gaits (run `pinospine study run {name}`)")
        p["db"].parent.mkdir(parents=True, exist_ok=True)
        with ResultStore(p["db"]) as store:
            store.import_rows(p["export"])
    with ResultStore(p["db"], readonly=True) as store:
        rows = [r for r in store.points(with_gait=True, formulation=v.formulation) if r["stage"] == STAGES[-1]]
    models = {}
    out = []
    for r, how in _selected(rows):
        res = reevaluate(json.loads(r["gait"]))
        if not res.complete:  # pragma: no cover - a stored complete gait re-evaluates (tests/test_study_results)
            continue
        if res.model not in models:
            models[res.model] = model_for(load_model(res.model), res.formulation)
        row = {"model": r["model"], "speed": r["speed"], "stride_frequency": r["stride_frequency"],
               "selection": how}
        row.update(ledger(res, models[res.model]))
        out.append(row)
    return out


def write_mechanism(name: str, root: str | Path = ".") -> Path:
    """Write ``docs/study/mechanism-<name>.csv`` (:data:`MECHANISM_COLUMNS`) from variant
    ``name``'s stored gaits; returns its path."""
    rows = mechanism_rows(name, root)
    path = Path(root) / "docs" / "study" / f"mechanism-{name}.csv"
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(MECHANISM_COLUMNS))
        w.writeheader()
        for row in rows:
            w.writerow({k: (f"{row[k]:.6g}" if isinstance(row.get(k), float) else row.get(k))
                        for k in MECHANISM_COLUMNS})
    tmp.replace(path)
    return path


def read_mechanism(name: str, root: str | Path = ".") -> list[dict]:
    """The committed ``docs/study/mechanism-<name>.csv`` (numbers as floats; [] when none)."""
    path = Path(root) / "docs" / "study" / f"mechanism-{name}.csv"
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return [{k: (v if k in ("model", "selection") else float(v) if v not in ("", None) else math.nan)
                 for k, v in r.items()} for r in csv.DictReader(f)]


_NAMES = {"1b2": "front touchdown (1b2)", "23": "front lift-off (23)", "34": "rear touchdown (34)",
          "41a": "rear lift-off (41a)"}


def mechanism_section(root: str | Path = ".") -> str:
    """The report's ground-ledger table from every committed ``docs/study/mechanism-*.csv``: per
    gait the absolute power and its ground and joint parts, then per stance transition the
    kinetic-energy change of the legs and of the torso and the ground's work (J), and the vertical
    impulse the stride received against ``m g / SF``; "" when none is committed."""
    from .markdown_tables import _f, _table
    from .study import VARIANTS

    table = []
    for name in VARIANTS:
        for r in read_mechanism(name, root):
            cells = [f"{r[f'{lab}_legs_energy_change']:+.0f} / {r[f'{lab}_torso_energy_change']:+.0f} / "
                     f"{r[f'{lab}_foot_work']:+.0f} / {r[f'{lab}_ankle_work']:+.0f}" for lab in STANCE_TRANSITIONS]
            table.append([f"`{name}`", r["model"], _f(r["speed"], "g"), _f(r["stride_frequency"], "g"),
                          r["selection"], _f(r["cost_of_transport"], ".3f"), _f(r["absolute_power_work"], ".0f"),
                          _f(r["absolute_power_ankle_work"], ".0f"),
                          _f(r["ground_dissipated"], ".0f"), _f(r["ground_charged"], ".0f"),
                          _f(r["foot_push_work"], ".0f"), _f(r["ankle_abs_work"], ".0f"),
                          _f(r["joint_impulse_power"], ".0f"), *cells,
                          f"{r['vertical_impulse_total']:.1f} / {r['weight_impulse']:.1f}"])
    if not table:
        return ""
    return _table(["variant", "model", "speed m/s", "SF 1/s", "gait", "CoT", "absolute power J",
                   "with the ankle actuated J", "ground dissipated J", "ground charged J (netted)",
                   "foot force's push J", "ankle |work| J", "joint impulses J"]
                  + [f"{_NAMES[lab]}: legs / torso / foot force / ankle J" for lab in STANCE_TRANSITIONS]
                  + ["vertical impulse / m g T N·s"], table)


__all__ = ["MECHANISM_COLUMNS", "SHARED_FREQUENCY", "STANCE_TRANSITIONS", "ledger", "mechanism_rows",
           "mechanism_section",
           "read_mechanism", "write_mechanism"]
