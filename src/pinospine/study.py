"""The study: the rigid-versus-spine answer under each formulation variant (docs/study.md).

Each variant is a formulation (:mod:`pinospine.formulation`) and a grid (the dissertation's,
or every other speed and stride frequency of it). A variant is computed by
:func:`run_variant` in chunks that fit a session (``minutes``): its sweep resumes from its
results database, and each chunk ends by writing what a later session (possibly on another
machine, without the database) resumes from and what the report reads:

- ``docs/study/<variant>.csv``: one row per stored point (final stage), the summary columns
  the report's tables come from;
- ``docs/study/<variant>.jsonl.gz``: every stored row with its gait (``pinospine import``
  reads it; :func:`run_variant` imports it when the database is missing).

The databases themselves (``study/<variant>.sqlite``) are not committed.
:func:`pinospine.study_report.write_report` writes ``docs/study.md`` from the CSV files.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

from .errors import PinospineError
from .formulation import KINETIC_ENERGY, LEGACY, Formulation
from .store import STAGES, ResultStore
from .sweep import PAPER_FREQUENCIES, PAPER_SPEEDS, sweep


@dataclass(frozen=True)
class Variant:
    """One formulation of the study and the grid it is computed on."""

    name: str
    formulation: Formulation
    thin: bool  # every other speed and stride frequency of the dissertation's grid
    purpose: str
    # computed from this other variant's stored gaits by the refinement pass (no annealing)
    source: str | None = None
    # every search of its sweep ends with the local refinement (search_gait(refine=True))
    refine: bool = False
    # stride frequencies added to the dissertation's per model (1/s): a grid both backs share
    extra_frequencies: tuple = ()
    # the variant this one changes one modelling choice of: the report compares the two at
    # the grid points both computed (docs/study.md, "Each option against the default")
    baseline: str | None = None
    # the sweep preset (budget ladder) it is computed with; None: the one `study run` is given
    preset: str | None = None
    # a variant of the same formulation whose stored points this one's store holds (imported from
    # its export at every run, a point stored better here kept): they seed this variant's added
    # grid points by continuation, and only the added points are searched
    extends: str | None = None

    def speeds(self) -> tuple[float, ...]:
        return PAPER_SPEEDS[::2] if self.thin else PAPER_SPEEDS

    def frequencies(self, model: str) -> tuple[float, ...]:
        f = PAPER_FREQUENCIES[model]
        f = f[::2] if self.thin else f
        extra = dict(self.extra_frequencies).get(model, ())
        return tuple(sorted(set(float(v) for v in f) | set(extra)))


# Above the dissertation's top stride frequency (4.5 /s), added to `common_grid` for both backs
# because the low-speed optima of both sat at 4.5 /s: a minimum at a grid's edge is not a
# minimum. 6.0 /s (a 1.0-1.5 m stride at 6-9 m/s, 0.17 s a stride) is above anything measured
# in running dogs (about 2-4 strides/s); it is in the grid to find where the model's cost turns
# up, not as a claim that such strides are anatomical.
_ABOVE = (4.8, 5.1, 5.4, 5.7, 6.0)
# `common_grid`'s (and `absolute_power`'s) additions: each back over the other's range, then both up to 6.0 /s
_COMMON_EXTRA = (("rigid", (3.3, 3.6, 3.9, 4.2, 4.5) + _ABOVE), ("articulated", (0.9, 1.2, 1.5, 1.8) + _ABOVE))
# The `min_stance` variant's shortest stance (s): 20 x the numerical floor of every phase, about
# the median stance of the study's mean-speed-timing optima (`legacy`, `dissertation_mapping`:
# 9-27 ms), the shortest stance the constructive seeds accept (seeding.STANCE_MIN_DURATION), and
# still 3-5 times shorter than a running dog's foot contact (about 60-100 ms at 6-9 m/s): a bound
# on the impulsive idealisation, not an anatomical value.
MIN_STANCE = 0.02
# The stride frequencies `absolute_power_ankle_long_strides` adds below `common_grid`'s 0.9 /s, for both
# backs: under the default measure the rigid back's cheapest gaits from 8 m/s lie at 0.9 /s, the grid's
# bottom edge. 0.6 /s is a 10-15 m stride at 6-9 m/s, far below anything measured in running dogs
# (about 2-4 strides/s); in the grid only to find where the model's cost turns up, not as a claim
# that such strides are anatomical.
_BELOW = (0.6, 0.75)
# the stride frequencies the `min_stance` variants add to every other one of the dissertation's grid:
# 0.9-5.7 /s for both backs (the range of `common_grid`, every other frequency)
_MIN_STANCE_EXTRA = (("rigid", (3.3, 3.9, 4.5, 5.1, 5.7)), ("articulated", (0.9, 1.5, 5.1, 5.7)))

# The formulation of every variant below but `absolute_power`: the default until 2026-12-22, when the
# default cost became the absolute power (docs/formulation.md, "The cost of transport's measure"). The
# variants named `default*` are the computations of that formulation; their names are their files'.
ACTUATOR_WORK = Formulation(cost="actuator_work")

VARIANTS: dict[str, Variant] = {v.name: v for v in (
    Variant("default", ACTUATOR_WORK, False,
            "the actuator-work formulation (the default until 2026-12-22): free timing, physical torque mapping, "
            "joint ranges, the cost of transport from every actuator's absolute work, each joint impulse at its net "
            "work (computed from the `kinetic_energy` variant's gaits by the refinement pass)",
            source="kinetic_energy"),
    Variant("joint_work", Formulation(cost="joint_work"), False,
            "`default` without the ground's positive work charged to the actuators: the joint impulses' and "
            "stance torques' absolute work only (computed from the `kinetic_energy` variant's gaits by the "
            "refinement pass, then from its neighbours')", source="kinetic_energy"),
    Variant("kinetic_energy", Formulation(cost=KINETIC_ENERGY), False,
            "`default` with the dissertation's cost of transport, eq. 3.11's kinetic-energy changes "
            "(the project's default before the actuator-work cost)"),
    Variant("legacy", LEGACY, True, "the formulation before the options: mean-speed timing, no joint ranges, "
            "eq. 3.11's cost"),
    Variant("dissertation_mapping", Formulation("mean_speed", "dissertation", False, None, KINETIC_ENERGY), True,
            "the dissertation's formulation as written: mean-speed timing, Appendix B's NON-PHYSICAL torque "
            "mapping, no joint ranges, eq. 3.11's cost"),
    Variant("mean_speed", Formulation("mean_speed", "physical", True, None, "actuator_work"), True,
            "`default` with mean-speed timing, searched from scratch with the refinement: isolates what free "
            "timing changes (compare `default_searched` at the same points)",
            refine=True, baseline="default_searched"),
    Variant("no_joint_limits", Formulation("free", "physical", False, None, "actuator_work"), True,
            "`default` without the anatomical joint ranges, searched from scratch with the refinement: isolates "
            "what the ranges change (compare `default_searched` at the same points)",
            refine=True, baseline="default_searched"),
    Variant("force_limit_work", Formulation("free", "physical", True, 50.0, "actuator_work"), True,
            "`default` with the 50 N*s foot impulse bound of §3.1.8.1 as a search constraint, searched from "
            "scratch with the refinement",
            refine=True, baseline="default_searched"),
    Variant("dissertation_work", Formulation("mean_speed", "dissertation", False, None, "actuator_work"), True,
            "the dissertation's formulation as written (mean-speed timing, Appendix B's NON-PHYSICAL torque "
            "mapping, no joint ranges) measured by the actuator work instead of eq. 3.11, searched from scratch "
            "with the refinement",
            refine=True, baseline="default_searched"),
    Variant("force_limit", Formulation("free", "physical", True, 50.0, KINETIC_ENERGY), True,
            "the `kinetic_energy` variant with the 50 N*s foot impulse bound of §3.1.8.1 as a search constraint"),
    Variant("default_annealed", ACTUATOR_WORK, True,
            "the actuator-work formulation searched from scratch (annealing, each search ending with the local "
            "refinement) instead of from the eq. 3.11 gaits: whether the default's answer depends on where its "
            "searches started", refine=True),
    Variant("default_searched", ACTUATOR_WORK, False,
            "the actuator-work formulation searched from scratch on the whole grid, each search ending with the local "
            "refinement by exact gradients (the quick budget, escalated while infeasible, neighbours' gaits as "
            "seeds): the pipeline that reaches the best found at the convergence points in 16-17 of 18 searches",
            refine=True),
    Variant("min_stance", Formulation(cost="actuator_work", min_stance=MIN_STANCE), True,
            "`default` with every stance lasting at least 20 ms (`min_stance=0.02`), on every other speed and on "
            "stride frequencies 0.9-5.7 /s for both backs: the cheapest gaits of `common_grid` shrink their stances "
            "to 1-5 ms, down to the 1 ms numerical floor of every phase (docs/formulation.md, \"Shortest stance\")",
            refine=True, baseline="common_grid", extra_frequencies=_MIN_STANCE_EXTRA),
    # the same bound halved and doubled: how the answer moves with the bound (the 40 ms one is about half a
    # running dog's foot contact at these speeds); same grid, same baseline
    Variant("min_stance_10ms", Formulation(cost="actuator_work", min_stance=MIN_STANCE / 2), True,
            "`min_stance` with the bound halved: every stance lasting at least 10 ms (`min_stance=0.01`)",
            refine=True, baseline="common_grid", extra_frequencies=_MIN_STANCE_EXTRA),
    Variant("min_stance_40ms", Formulation(cost="actuator_work", min_stance=2 * MIN_STANCE), True,
            "`min_stance` with the bound doubled: every stance lasting at least 40 ms (`min_stance=0.04`), about "
            "half a running dog's foot contact at these speeds",
            refine=True, baseline="common_grid", extra_frequencies=_MIN_STANCE_EXTRA),
    Variant("default_paper", ACTUATOR_WORK, False,
            "the actuator-work formulation on the whole grid exactly as `pinospine sweep --preset paper` computes it "
            "(every search ending with the refinement, escalating quick -> standard -> paper while infeasible): "
            "the end-to-end measurement of the paper preset (docs/search.md); against `default_searched` (the same "
            "formulation, grid and first rung, another order of neighbours' seeds) it measures how far the search's "
            "result still moves", refine=True, preset="paper", baseline="default_searched"),
    Variant("common_grid", ACTUATOR_WORK, False,
            "`default_searched` with the stride-frequency ranges of the two backs extended over each other's "
            "(rigid up to 4.5 /s, articulated down to 0.9 /s) and then both up to 6.0 /s: the dissertation's grids "
            "give the backs different ranges, and the low-speed optima of both sat at 4.5 /s, the top of the "
            "first common grid", refine=True,
            extra_frequencies=_COMMON_EXTRA),
    # every joint impulse booked through it: the cheapest gaits of the actuator-work variants reverse
    # joint rates within impulses, which the mean-rate rule books at the net (zero) work
    Variant("absolute_power", Formulation(cost="absolute_power"), False,
            "`common_grid` with each joint impulse booked at its actuator's absolute work through the impulse "
            "(`cost=\"absolute_power\"`, |power| integrated while the rate moves linearly from before to after) "
            "instead of its net work: the cheapest `common_grid` gaits reverse joint rates within impulses, which "
            "the mean-rate rule books as if a lossless spring at the joint returned the braking energy (computed "
            "from `common_grid`'s gaits by the refinement pass, then from its neighbours'; docs/formulation.md)",
            source="common_grid", baseline="common_grid", refine=True,
            extra_frequencies=_COMMON_EXTRA),
    Variant("absolute_power_paper", Formulation(cost="absolute_power"), False,
            "the absolute power (ankle and foot force netted; the default for a few hours of 2026-12-22) on the "
            "dissertation's grid exactly as `pinospine sweep --preset paper` computes it, searched from scratch "
            "(annealing, each search ending with the local refinement, escalating quick -> standard -> paper while "
            "infeasible): the end-to-end measurement of the paper preset under that measure, and against "
            "`absolute_power` (started from `common_grid`'s gaits) whether the answer depends on where the "
            "searches started", refine=True, preset="paper",
            baseline="absolute_power"),
    Variant("absolute_power_searched", Formulation(cost="absolute_power"), False,
            "the absolute power (ankle and foot force netted; the default for a few hours of 2026-12-22) on "
            "`common_grid`'s grid (both backs over 0.9-6.0 strides/s) searched from scratch, each search ending with "
            "the local refinement: whether the rigid back's cheapest gaits above the dissertation's range (3.6-4.2 "
            "strides/s in `absolute_power`) survive a search that did not start from the actuator-work optima (at "
            "the dissertation's points its sweep repeats `absolute_power_paper`'s, the same deterministic first rung; "
            "stopped at 167 of 266 points when the measure changed)", refine=True, baseline="absolute_power",
            extra_frequencies=_COMMON_EXTRA),
    # the ankle an actuator of its own (the default since 2026-12-22, afternoon): the cheapest absolute-power
    # gaits net the ankle impulse's positive work against the foot force's loss (docs/study.md, "The ground ledger")
    Variant("absolute_power_ankle", Formulation(cost="absolute_power_ankle"), False,
            "the default formulation (the absolute power with the ankle actuated: the ankle impulse's |power| "
            "through it and the foot force's positive work each charged, `cost=\"absolute_power_ankle\"`) on "
            "`common_grid`'s grid, computed from `absolute_power`'s gaits by the refinement pass: the cheapest "
            "`absolute_power` gaits let the ankle impulse's positive work pay for the foot force's loss at the "
            "touchdowns, and its negative work refund the foot force's push at the lift-offs, within one contact "
            "(docs/formulation.md, \"The cost of transport's measure\")",
            source="absolute_power", baseline="absolute_power", refine=True, extra_frequencies=_COMMON_EXTRA),
    Variant("absolute_power_ankle_paper", Formulation(cost="absolute_power_ankle"), False,
            "the default formulation (the absolute power with the ankle actuated) on the dissertation's grid exactly "
            "as `pinospine sweep --preset paper` computes it, searched from scratch: whether the answer depends on "
            "where `absolute_power_ankle`'s searches started", refine=True, preset="paper",
            baseline="absolute_power_ankle"),
    Variant("absolute_power_ankle_long_strides", Formulation(cost="absolute_power_ankle"), False,
            "`absolute_power_ankle` with both backs also searched at 0.6 and 0.75 strides/s, below `common_grid`'s "
            "0.9 /s, where the rigid back's cheapest gaits lie from 8 m/s: whether the optimum at the grid's edge "
            "is the model's (its store starts with `absolute_power_ankle`'s points, which seed the added ones by "
            "continuation; each added search ends with the local refinement)", refine=True,
            extra_frequencies=tuple((m, f + _BELOW) for m, f in _COMMON_EXTRA), extends="absolute_power_ankle"),
    # the shortest-stance bound under the default: the absolute-power optima still shrink their stances to 1-26 ms
    Variant("absolute_power_ankle_min_stance", Formulation(cost="absolute_power_ankle", min_stance=MIN_STANCE), True,
            "the default formulation (the absolute power with the ankle actuated) with every stance lasting at "
            "least 20 ms (`min_stance=0.02`), on `min_stance`'s grid (every other speed, 0.9-5.7 strides/s for both "
            "backs): whether the answer survives stances long enough to be more than a pair of impulses (computed "
            "from `min_stance`'s gaits, which already keep the bound, by the refinement pass)",
            source="min_stance", baseline="absolute_power_ankle", refine=True, extra_frequencies=_MIN_STANCE_EXTRA),
    # the same bound halved and doubled under the default, from the actuator-work gaits that keep them
    Variant("absolute_power_ankle_min_stance_10ms",
            Formulation(cost="absolute_power_ankle", min_stance=MIN_STANCE / 2), True,
            "`absolute_power_ankle_min_stance` with the bound halved: every stance lasting at least 10 ms "
            "(computed from `min_stance_10ms`'s gaits by the refinement pass)",
            source="min_stance_10ms", baseline="absolute_power_ankle", refine=True,
            extra_frequencies=_MIN_STANCE_EXTRA),
    Variant("absolute_power_ankle_min_stance_40ms",
            Formulation(cost="absolute_power_ankle", min_stance=2 * MIN_STANCE), True,
            "`absolute_power_ankle_min_stance` with the bound doubled: every stance lasting at least 40 ms, about "
            "half a running dog's foot contact at these speeds (computed from `min_stance_40ms`'s gaits by the "
            "refinement pass)",
            source="min_stance_40ms", baseline="absolute_power_ankle", refine=True,
            extra_frequencies=_MIN_STANCE_EXTRA),
)}

SUMMARY = ("model", "speed", "stride_frequency", "feasible", "complete", "cost_of_transport", "total_work",
           "violation_measure", "max_impulse_force", "max_vertical_impulse", "max_impulsive_torque",
           "max_impulsive_torque_joint", "max_impulsive_torque_where", "stance_fraction", "dominant_part",
           "dominant_share", "midflight_joint_impulse", "stance_joint_impulse", "kinetic_energy_work", "actuator_work",
           "joint_work", "ground_positive_work", "absolute_power_work", "absolute_power_hips", "absolute_power_knees",
           "absolute_power_spine", "absolute_power_ground", "absolute_power_ankle_work", "ankle_abs_work",
           "foot_push_work", "budget", "rng", "restarts",
           "evaluations", "wall_time", "seed_origin", "seed_point", "formulation", "physical")


def variant(name: str) -> Variant:
    if name not in VARIANTS:
        raise PinospineError(f"variant must be one of {', '.join(VARIANTS)}; got {name!r}")
    return VARIANTS[name]


def paths(name: str, root: str | Path = ".") -> dict[str, Path]:
    root = Path(root)
    return {"db": root / "study" / f"{name}.sqlite", "csv": root / "docs" / "study" / f"{name}.csv",
            "export": root / "docs" / "study" / f"{name}.jsonl.gz"}


def run_variant(name: str, minutes: float = 60.0, *, root: str | Path = ".", workers: int | None = None,
                preset: str | None = None, models=("rigid", "articulated"), progress: bool = True,
                rng: int = 0, retry_infeasible: bool = False) -> dict:
    """Compute (or continue) variant ``name`` for at most ``minutes`` (no point starts after
    that), then write its CSV summary and compressed export. ``preset``: the budget ladder
    (default: the variant's own, else ``"standard"``; a variant that has its own refuses
    another). ``retry_infeasible``: search the stored infeasible points again (e.g. with
    ``preset="paper"``; a variant computed from another's gaits refines them again from the
    source's). Returns what was done."""
    v = variant(name)
    if v.preset is not None and preset is not None and preset != v.preset:
        raise PinospineError(f"variant {name!r} is computed with the {v.preset!r} preset; got preset={preset!r}")
    preset = preset or v.preset or "standard"
    p = paths(name, root)
    p["db"].parent.mkdir(parents=True, exist_ok=True)
    p["csv"].parent.mkdir(parents=True, exist_ok=True)
    imported = 0
    if not p["db"].exists() and p["export"].exists():  # a new machine: resume from the committed export
        with ResultStore(p["db"]) as store:
            imported = store.import_rows(p["export"])
    if v.extends is not None:  # the extended variant's points, on every run: its later fixes reach this one
        ext = paths(v.extends, root)["export"]
        if variant(v.extends).formulation != v.formulation:
            raise PinospineError(f"variant {name!r} extends {v.extends!r}, whose formulation differs")
        if not ext.exists():
            raise PinospineError(f"variant {name!r} extends {v.extends!r}'s points: run that first")
        with ResultStore(p["db"]) as store:  # a point stored better here is kept (import_rows: "better")
            imported += store.import_rows(ext)
    out = {"variant": name, "imported": imported}
    if v.source is not None:  # from the source variant's gaits, refined under this formulation
        from .refinement_pass import refine_store

        src = paths(v.source, root)["export"]
        if not src.exists():
            raise PinospineError(f"variant {name!r} is computed from {v.source!r}'s gaits: run that first")
        with ResultStore(p["db"]) as store:
            out["imported"] += store.import_rows(src)
        out.update(refine_store(p["db"], formulation=v.formulation, from_formulation=variant(v.source).formulation,
                                workers=workers, time_limit=minutes * 60.0, progress=progress, models=models,
                                retry_infeasible=retry_infeasible))
        write_outputs(name, root)
        return out
    # both models in one sweep: the coordinator alternates between their frontiers
    rep = sweep(list(models), v.speeds(), {m: v.frequencies(m) for m in models}, preset=preset, db=p["db"],
                workers=workers, rng=rng, progress=progress, formulation=v.formulation, time_limit=minutes * 60.0,
                retry_infeasible=retry_infeasible, refine=v.refine)
    out.update({"done": len(rep.done), "feasible": sum(d["feasible"] for d in rep.done), "skipped": len(rep.skipped),
                "pending": len(rep.pending), "failed": len(rep.failed), "retried": len(rep.retried),
                "wall_time": rep.wall_time})
    write_outputs(name, root)
    return out


def refine_variant(name: str, minutes: float = 60.0, *, root: str | Path = ".", workers: int | None = None,
                   neighbours: bool = False, again: bool = False, progress: bool = True) -> dict:
    """A refinement pass over variant ``name``'s stored points (:func:`pinospine.refine_store`:
    each stored gait refined locally, with ``neighbours`` also from its feasible neighbours'
    gaits) for at most ``minutes`` (no point starts after that), then its CSV summary and export
    rewritten. Resumes from the committed export on a new machine."""
    from .refinement_pass import refine_store

    v = variant(name)
    p = paths(name, root)
    imported = 0
    if not p["db"].exists() and p["export"].exists():
        p["db"].parent.mkdir(parents=True, exist_ok=True)
        with ResultStore(p["db"]) as store:
            imported = store.import_rows(p["export"])
    if not p["db"].exists():
        raise PinospineError(f"variant {name!r} has no stored points to refine (run `pinospine study run {name}`)")
    out = {"variant": name, "imported": imported}
    out.update(refine_store(p["db"], formulation=v.formulation, workers=workers, neighbours=neighbours, again=again,
                            time_limit=minutes * 60.0, progress=progress))
    write_outputs(name, root)
    return out


def write_outputs(name: str, root: str | Path = ".") -> int:
    """Write variant ``name``'s CSV summary and compressed export from its database."""
    p = paths(name, root)
    p["csv"].parent.mkdir(parents=True, exist_ok=True)
    with ResultStore(p["db"], readonly=True) as store:
        rows = summary_rows(store, variant(name).formulation)
        store.export_rows(p["export"], formulation=variant(name).formulation)
    tmp = p["csv"].with_name(p["csv"].name + ".tmp")
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(SUMMARY))
        w.writeheader()
        w.writerows(rows)
    tmp.replace(p["csv"])
    return len(rows)


def _by_actuator(parts: dict | None) -> dict:
    """The summary's split of the absolute power (J): hips, knees, spine (0 for a rigid back) and
    the ground's positive work charged to the legs (``energetics.absolute_power``'s split by actuator)."""
    if not parts:
        return dict.fromkeys(("absolute_power_hips", "absolute_power_knees", "absolute_power_spine",
                              "absolute_power_ground"))
    return {"absolute_power_hips": parts.get("hip_rear", 0.0) + parts.get("hip_front", 0.0),
            "absolute_power_knees": parts.get("knee_rear", 0.0) + parts.get("knee_front", 0.0),
            "absolute_power_spine": parts.get("spine", 0.0), "absolute_power_ground": parts.get("ground", 0.0)}


def summary_rows(store: ResultStore, formulation: Formulation) -> list[dict]:
    """One summary dict per stored point (final stage) of ``formulation``, with what the
    report needs from its gait document (stance fraction, the part of the stride that does the
    most work, the largest joint impulses at mid-flight and at the stance transitions)."""
    out = []
    for r in store.points(with_gait=True, formulation=formulation):
        if r["stage"] != STAGES[-1]:
            continue
        g = json.loads(r["gait"])
        met = g.get("metrics") or {}
        cost = (g.get("formulation") or {}).get("cost")
        if r["complete"] and ("joint_work" not in met or "absolute_power_by_actuator" not in met or (
                "absolute_power_ankle_work" not in met and cost in ("absolute_power", "absolute_power_ankle"))):
            # stored before the four measures were reported as they are now (the actuator work
            # charged with the ground's positive work; the absolute power): measured on the
            # re-evaluated gait
            from .gait import reevaluate

            again = reevaluate(g).metrics
            keys = ("absolute_power_work", "absolute_power_parts", "absolute_power_by_actuator",
                    "absolute_power_ankle_work", "absolute_power_ankle_by_actuator")
            if "joint_work" not in met:
                keys += ("kinetic_energy_work", "actuator_work", "actuator_work_parts", "joint_work")
            met = {**met, **{k: again.get(k) for k in keys}}
        shares = met.get("work_shares") or {}
        if cost in ("actuator_work", "joint_work") and met.get("actuator_work"):
            shares = {k: v / met["actuator_work"] for k, v in (met.get("actuator_work_parts") or {}).items()}
        elif cost == "absolute_power" and met.get("absolute_power_work"):
            shares = {k: v / met["absolute_power_work"] for k, v in (met.get("absolute_power_parts") or {}).items()}
        elif cost == "absolute_power_ankle" and met.get("absolute_power_ankle_work"):
            shares = {k: v / met["absolute_power_ankle_work"]
                      for k, v in (met.get("absolute_power_ankle_parts") or {}).items()}
        dom = max(shares.items(), key=lambda kv: kv[1] if kv[1] is not None else -1.0, default=(None, None))
        mid, stance = math.nan, math.nan
        for t in g.get("transitions", []):
            joints = [abs(v) for v in (t.get("impulses") or {}).get("joints", {}).values()]
            if not joints:
                continue
            if t["label"] == "1a1b":
                mid = max(joints)
            else:
                stance = max(max(joints), stance) if math.isfinite(stance) else max(joints)
        row = {k: r.get(k) for k in SUMMARY if k in r}
        row.update({"stance_fraction": met.get("stance_fraction"), "dominant_part": dom[0], "dominant_share": dom[1],
                    "kinetic_energy_work": met.get("kinetic_energy_work", r.get("total_work")),
                    "actuator_work": met.get("actuator_work"), "joint_work": met.get("joint_work"),
                    "absolute_power_work": met.get("absolute_power_work"),
                    **_by_actuator(met.get("absolute_power_by_actuator")),
                    "absolute_power_ankle_work": met.get("absolute_power_ankle_work"),
                    "ankle_abs_work": (met.get("absolute_power_ankle_by_actuator") or {}).get("ankle"),
                    "foot_push_work": (met.get("absolute_power_ankle_by_actuator") or {}).get("ground"),
                    "ground_positive_work": (met["actuator_work"] - met["joint_work"]
                                             if met.get("actuator_work") is not None
                                             and met.get("joint_work") is not None else None),
                    "midflight_joint_impulse": mid, "stance_joint_impulse": stance,
                    "feasible": int(bool(r["feasible"])), "complete": int(bool(r["complete"]))})
        out.append(row)
    out.sort(key=lambda row: (row["model"], row["speed"], row["stride_frequency"]))
    return out


# Six points per model spread over the grid (low / middle / high speed, low / high stride
# frequency), for the convergence check in search effort.
CONVERGENCE_POINTS = {
    "rigid": ((6.0, 1.2), (6.0, 2.4), (7.5, 1.5), (7.5, 2.7), (9.0, 1.2), (9.0, 2.4)),
    "articulated": ((6.0, 2.43), (6.0, 3.81), (7.5, 2.89), (7.5, 4.27), (9.0, 2.43), (9.0, 3.81)),
}
# Two more per model where the absolute power's cheapest gaits lie, outside each back's range on the
# dissertation's grid (rigid 3.6-4.2, articulated 1.2-2.2 strides/s at 6-8 m/s in `absolute_power`):
# searched as well for a variant whose grid has them (`common_grid`'s stride frequencies)
CONVERGENCE_COMMON_POINTS = {
    "rigid": ((6.0, 3.9), (7.5, 3.9)),
    "articulated": ((6.0, 1.5), (7.5, 1.5)),
}
CONVERGENCE_BUDGETS = ("quick", "standard", "paper")
# the paper budget (30,000 evaluations a search) at three of them per model, one per speed with low
# and high stride frequencies mixed: 18 searches, about an hour on 2 cores
CONVERGENCE_PAPER_POINTS = {
    "rigid": ((6.0, 2.4), (7.5, 1.5), (9.0, 1.2)),
    "articulated": ((6.0, 2.43), (7.5, 4.27), (9.0, 2.43)),
}


def convergence_points(variant_name: str) -> dict[str, tuple]:
    """The points :func:`convergence` searches for variant ``variant_name``: :data:`CONVERGENCE_POINTS`,
    and :data:`CONVERGENCE_COMMON_POINTS` where the variant's grid has their stride frequencies."""
    v = variant(variant_name)
    out = {}
    for m, pts in CONVERGENCE_POINTS.items():
        extra = tuple(p for p in CONVERGENCE_COMMON_POINTS[m] if any(
            math.isclose(p[1], f) for f in v.frequencies(m)) and any(math.isclose(p[0], s) for s in v.speeds()))
        out[m] = pts + extra
    return out


def convergence(minutes: float = 60.0, *, root: str | Path = ".", workers: int | None = None,
                rngs=(0, 1, 2), budgets=CONVERGENCE_BUDGETS, variant_name: str = "default",
                progress: bool = True, refine: bool = False, points=None) -> int:
    """Search each of :func:`convergence_points` (or ``points``, the same form: ``{model:
    ((speed, stride frequency), ...)}``) at every budget and annealer seed (the same
    starts each time: the built-in and shipped seeds and the gaits the variant's study stored
    at the point's neighbours, not at the point itself), appending one row per search to
    ``docs/study/convergence-<variant>.csv``; searches already in that file are skipped, and no
    search starts after ``minutes``. ``refine``: the searches end with the local refinement
    (``search_gait(refine=True)``; budget labels ``quick+refine`` ...). Returns the number of
    searches made."""
    import os
    import time as _time
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    v = variant(variant_name)
    for b in budgets:
        if b not in CONVERGENCE_BUDGETS:
            raise ValueError(f"budgets: each must be one of {', '.join(CONVERGENCE_BUDGETS)}; got {b!r}")
    chosen = points if points is not None else convergence_points(variant_name)
    for m in chosen:
        if m not in CONVERGENCE_POINTS:
            raise ValueError(f"points: models must be among {', '.join(CONVERGENCE_POINTS)}; got {m!r}")
    path = Path(root) / "docs" / "study" / f"convergence-{variant_name}.csv"
    path.parent.mkdir(parents=True, exist_ok=True)
    done = set()
    if path.exists():
        with path.open(newline="") as f:
            done = {(r["model"], float(r["speed"]), float(r["stride_frequency"]), r["budget"], int(r["rng"]))
                    for r in csv.DictReader(f)}
    stored = {}
    p = paths(variant_name, root)
    db = p["db"]
    if not db.exists() and p["export"].exists():  # a new machine: the neighbours' gaits from the export
        db.parent.mkdir(parents=True, exist_ok=True)
        with ResultStore(db) as store:
            store.import_rows(p["export"])
    if db.exists():
        with ResultStore(db, readonly=True) as store:
            for m in chosen:
                stored[m] = {(r["speed"], r["stride_frequency"]): {"feasible": bool(r["feasible"]),
                                                                   "complete": bool(r["complete"]),
                                                                   "decision": json.loads(r["gait"])["decision"]}
                             for r in store.points(m, with_gait=True, formulation=v.formulation)
                             if r["stage"] == STAGES[-1]}
    from .continuation import neighbour_radius, neighbour_seeds

    # budget-major, then annealer seed: a chunk cut short by ``minutes`` has finished whole
    # budgets (every point at quick, then standard, then paper with rng 0 ...) rather than a
    # few points at every budget
    seeds = {(m, sp, sf): neighbour_seeds(stored.get(m, {}), (sp, sf), neighbour_radius(stored.get(m, {})))
             for m, pts in chosen.items() for sp, sf in pts}
    suffix = "+refine" if refine else ""
    jobs = [(m, sp, sf, b, r, seeds[m, sp, sf], v.formulation, refine)
            for b in budgets for r in rngs for m, pts in chosen.items() for sp, sf in pts
            if (m, sp, sf, f"{b}{suffix}", r) not in done]
    fields = ["model", "speed", "stride_frequency", "budget", "rng", "feasible", "cost_of_transport",
              "violation_measure", "evaluations", "wall_time", "seed_origin"]
    new = not path.exists()
    t_end = _time.perf_counter() + minutes * 60.0
    count = 0
    with path.open("a", newline="") as f, ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1) as pool:
        w = csv.DictWriter(f, fieldnames=fields)
        if new:
            w.writeheader()
        running = set()
        while jobs or running:
            while jobs and len(running) < (workers or os.cpu_count() or 1) and _time.perf_counter() < t_end:
                running.add(pool.submit(_convergence_search, *jobs.pop(0)))
            if not running:
                break
            finished, running = wait(running, return_when=FIRST_COMPLETED)
            for fut in finished:
                w.writerow(fut.result())
                f.flush()
                count += 1
                if progress:
                    print(f"convergence: {count} searches", flush=True)
    return count


def _convergence_search(model, speed, sf, budget, rng, seeds, form, refine=False) -> dict:
    from .search import search_gait

    r = search_gait(model, speed, sf, seed=seeds or None, budget=budget, rng=rng, progress=False, formulation=form,
                    refine=refine)
    g = r.best
    label = f"{budget}+refine" if refine else str(budget)
    return {"model": model, "speed": speed, "stride_frequency": sf, "budget": label, "rng": rng,
            "feasible": int(g.feasible), "cost_of_transport": g.cost_of_transport,
            "violation_measure": g.violation_measure, "evaluations": r.evaluations, "wall_time": r.wall_time,
            "seed_origin": r.seed_origin}


def read_summary(name: str, root: str | Path = ".") -> list[dict]:
    """The committed CSV summary of variant ``name`` (numbers as floats; [] when none yet)."""
    path = paths(name, root)["csv"]
    if not path.exists():
        return []
    rows = []
    with path.open(newline="") as f:
        for r in csv.DictReader(f):
            for k, val in r.items():
                if k in ("model", "max_impulsive_torque_joint", "max_impulsive_torque_where", "dominant_part",
                         "budget", "seed_origin", "seed_point", "formulation"):
                    continue
                r[k] = float(val) if val not in ("", None) else math.nan
            rows.append(r)
    return rows


__all__ = [
    "ACTUATOR_WORK",
    "CONVERGENCE_COMMON_POINTS",
    "CONVERGENCE_PAPER_POINTS",
    "CONVERGENCE_POINTS",
    "VARIANTS",
    "Variant",
    "convergence",
    "convergence_points",
    "paths",
    "read_summary",
    "refine_variant",
    "run_variant",
    "summary_rows",
    "variant",
    "write_outputs",
]
