"""Write the generated tables of docs/robots.md (``python tools/robots_table.py``).

The parameter tables come from the models themselves (the dissertation's two built-in models
and every robot the installed example-robot-data ships, as :mod:`pinospine.robots` derives
them). The quick-budget answer comes from ``docs/robots/quick.csv``, which ``--compute``
rewrites first: the quick preset of ``pinospine sweep`` (two stride frequencies per back at
the Froude-scaled reference speed, the quick budget, one worker, rng 0) for both backs of the
dissertation's model and of every robot — about 45 searches, a few minutes; the gaits are
kept in ``docs/robots/quick.jsonl.gz`` (``pinospine import`` reads it). ``--check`` exits 1
when docs/robots.md is not what the tables give.

A block sits between ``<!-- robots-table: NAME -->`` and ``<!-- end robots-table -->``.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import json
import math
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "robots.md"
CSV = ROOT / "docs" / "robots" / "quick.csv"
EXPORT = ROOT / "docs" / "robots" / "quick.jsonl.gz"
BLOCK = re.compile(r"(<!-- robots-table: (?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- end robots-table -->)", re.S)
FIELDS = ("model", "speed", "stride_frequency", "feasible", "cost_of_transport", "violation_measure", "violations",
          "evaluations", "wall_time")


def _robots() -> list[str]:
    from pinospine import robots

    return [r for r, path in robots.available().items() if path is not None]


def _models() -> list[tuple[str, str, str]]:
    """``(label, rigid model, spine model)``: the dissertation's first, then every shipped robot."""
    from pinospine import robots

    return [("dissertation (24 kg)", "rigid", "articulated")] + [
        (f"{r}: {robots.ROBOTS[r][1]}", r, r + robots.SPINE_SUFFIX) for r in _robots()]


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows]) + "\n"


def _g(v: float, digits: int = 3) -> str:
    return f"{v:.{digits}g}"


def _nominal(name: str) -> np.ndarray:
    from pinospine import load_model, robots

    parsed = robots.parse_name(name)
    return np.zeros(load_model(name).n) if parsed is None else np.array(robots.derivation(*parsed).nominal)


def _pitch(name: str) -> float:
    """Whole-body pitch inertia about the centre of mass in the nominal pose (kg*m^2)."""
    import pinocchio as pin

    from pinospine import load_model

    m = load_model(name)
    d = m.pin_model.createData()
    pin.ccrba(m.pin_model, d, m.cmap.P @ _nominal(name), np.zeros(m.n))
    return float(d.Ig.inertia[1, 1])


def _segment(m, body: str) -> tuple[float, float, float, float]:
    """``(mass, I about its centre of mass, centre of mass along the segment from the proximal
    joint, across it (+ forward in its frame))`` of one body."""
    pm = m.pin_model
    jid = next(j for j, b in m.body_names.items() if b == body)
    y = pm.inertias[jid]
    return float(y.mass), float(y.inertia[1, 1]), float(-y.lever[2]), float(y.lever[0])


def _lengths(m, side: str) -> tuple[float, float]:
    pm = m.pin_model
    return (float(np.linalg.norm(pm.jointPlacements[pm.getJointId(f"knee_{side}")].translation)),
            float(np.linalg.norm(pm.frames[pm.getFrameId(f"foot_{side}")].placement.translation)))


def parameters() -> str:
    from pinospine import load_model

    rows = []
    for label, rigid, _ in _models():
        m = load_model(rigid)
        a = float(np.linalg.norm(m.pin_model.jointPlacements[m.pin_model.getJointId("hip_front")].translation))
        torso = _segment(m, "torso")
        legs = []
        for side in ("rear", "front"):
            up, lo = _segment(m, f"{side}_upper_leg"), _segment(m, f"{side}_lower_leg")
            l2, l1 = _lengths(m, side)
            legs.append((l2, l1, up, lo))
        same = all(math.isclose(x, y, rel_tol=1e-6, abs_tol=1e-9) for x, y in zip(
            (legs[0][0], legs[0][1], legs[0][2][0], legs[0][2][1], legs[0][3][0], legs[0][3][1]),
            (legs[1][0], legs[1][1], legs[1][2][0], legs[1][2][1], legs[1][3][0], legs[1][3][1]), strict=True))
        shown = legs[:1] if same else legs
        leg_mass = sum(s[2][0] + s[3][0] for s in legs)

        def seg(s):
            return f"{_g(s[0])} / {_g(s[1])} / {s[2]:.3f}{'' if abs(s[3]) < 5e-4 else f' ({s[3]:+.3f})'}"

        rows.append([label, f"{m.total_mass:.2f}", f"{torso[0]:.2f} / {_g(torso[1])}", f"{2 * a:.3f}",
                     " ; ".join(f"{l2:.3f} / {l1:.3f}" for l2, l1, _, _ in shown),
                     " ; ".join(seg(up) for _, _, up, _ in shown), " ; ".join(seg(lo) for _, _, _, lo in shown),
                     f"{100 * leg_mass / m.total_mass:.0f} %", f"{_pitch(rigid):.4g}",
                     f"{_pitch(rigid) / (m.total_mass * a * a):.2f}"])
    return _table(["model", "mass kg", "torso kg / I kg·m²", "hip-hip 2a m", "thigh l2 / shank l1 m",
                   "virtual thigh kg / I kg·m² / CoM m", "virtual shank kg / I kg·m² / CoM m", "legs' share",
                   "whole-body I_yy kg·m²", "I_yy / (M a²)"], rows)


def spine() -> str:
    from pinospine import load_model

    rows = []
    for label, _, art in _models():
        m = load_model(art)
        halves = [_segment(m, b) for b in ("rear_torso", "front_torso")]  # CoM from the spine joint: hypot
        rows.append([label] + [f"{mass:.3f} / {_g(inertia)} / {math.hypot(along, across):.3f}"
                               for mass, inertia, along, across in halves] + [f"{_pitch(art):.4g}"])
    return _table(["model", "rear half kg / I kg·m² / CoM from spine m", "front half kg / I kg·m² / CoM from spine m",
                   "whole-body I_yy kg·m²"], rows)


def scaling() -> str:
    from pinospine import load_model, robots

    sweep = importlib.import_module("pinospine.sweep")
    rows = []
    for label, rigid, art in _models():
        m = load_model(rigid)
        grid = sweep.grid([rigid, art], preset="paper")
        speeds = sorted({p.speed for p in grid})
        fr = {name: sorted({p.stride_frequency for p in grid if p.model == name}) for name in (rigid, art)}
        t = robots.torque_scale(m)
        from pinospine.constraints import physical_limits
        from pinospine.decision import default_torques

        tq = default_torques(m)
        lim = physical_limits(m)
        rows.append([label, f"{robots.leg_length(m):.3f}", f"{robots.froude_scale(m):.4f}",
                     f"{sweep.reference(rigid)[0]:g}", f"{sweep.reference(rigid)[1]:g} / {sweep.reference(art)[1]:g}",
                     f"{speeds[0]:g}–{speeds[-1]:g}", f"{fr[rigid][0]:g}–{fr[rigid][-1]:g}",
                     f"{fr[art][0]:g}–{fr[art][-1]:g}", f"{t:.3g}", f"{tq['hip_rear']:.3g} / {tq['hip_front']:.3g}",
                     f"±{lim.torque:.3g}", f"{lim.ankle_impulse:.3g}", f"{lim.touchdown_foot_speed:.3g}",
                     f"{lim.impulse:.3g}"])
    return _table(["model", "leg length L m", "Froude scale s", "reference speed m/s", "reference SF rigid / spine 1/s",
                   "paper grid speeds m/s", "SF rigid 1/s", "SF spine 1/s", "torque scale",
                   "default stance torques N·m", "torque bound N·m", "ankle impulse bound N·m·s",
                   "touchdown foot speed bound m/s", "reference foot impulse N·s"], rows)


def quick() -> str:
    if not CSV.is_file():
        return "(no results yet: run `python tools/robots_table.py --compute`)\n"
    with CSV.open() as f:
        rows = list(csv.DictReader(f))
    by_model: dict[str, list[dict]] = {}
    for r in rows:
        by_model.setdefault(r["model"], []).append(r)

    def best(name):
        """``(best CoT or None, its cell, feasible points, points)`` of one model."""
        pts = by_model.get(name, [])
        ok = [p for p in pts if p["feasible"] == "1"]
        if ok:
            p = min(ok, key=lambda p: float(p["cost_of_transport"]))
            cot, sf = float(p["cost_of_transport"]), float(p["stride_frequency"])
            return cot, f"**{cot:.3f}** ({sf:g} /s)", len(ok), len(pts)
        if not pts:
            return None, "–", 0, 0
        p = min(pts, key=lambda p: float(p["violation_measure"]))
        cell = (f"none (least violation {float(p['violation_measure']):.2g} at {float(p['stride_frequency']):g} /s: "
                f"{', '.join(p.get('violations', '').split()) or '?'})")
        return None, cell, 0, len(pts)

    out = []
    for label, rigid, art in _models():
        speeds = {float(r["speed"]) for r in by_model.get(rigid, []) + by_model.get(art, [])}
        cr, tr, nr, totr = best(rigid)
        ca, ta, na, tota = best(art)
        ratio = f"{ca / cr:.2f}" if cr and ca else "–"
        out.append([label, ", ".join(f"{v:g}" for v in sorted(speeds)) or "–", tr, ta, ratio,
                    f"{nr}/{totr} ; {na}/{tota}"])
    return _table(["model", "speed m/s", "best CoT rigid (SF)", "best CoT spine (SF)", "spine / rigid",
                   "feasible points rigid ; spine"], out)


GENERATORS = {"parameters": parameters, "spine": spine, "scaling": scaling, "quick": quick}


def compute(workers: int = 1) -> None:
    """Run the quick preset for both backs of every model into a fresh store (each search ending
    with the local refinement); write the CSV and the export."""
    import pinospine as ps
    from pinospine.formulation import Formulation

    names = [n for _, rigid, art in _models() for n in (rigid, art)]
    with tempfile.TemporaryDirectory() as tmp:
        db = Path(tmp) / "robots.sqlite"
        # the measure the committed table was computed with (the default until the ankle became an
        # actuator of its own, 2026-12-22 afternoon), so that --compute reproduces it
        form = Formulation(cost="absolute_power")
        rep = ps.sweep(names, preset="quick", db=db, workers=workers, rng=0, progress=True, refine=True,
                       formulation=form)
        if rep.failed:
            raise SystemExit(f"failed points: {rep.failed}")
        with ps.ResultStore(db) as store:
            rows = [r for r in store.points(with_gait=True) if r["stage"] == "optimisation"]
            CSV.parent.mkdir(parents=True, exist_ok=True)
            store.export_rows(EXPORT)
    with CSV.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS, extrasaction="ignore")
        w.writeheader()
        for r in sorted(rows, key=lambda r: (names.index(r["model"]), r["speed"], r["stride_frequency"])):
            names = sorted({v["name"] for v in json.loads(r["gait"])["violations"]})
            w.writerow({**r, "feasible": int(bool(r["feasible"])), "violations": " ".join(names),
                        "wall_time": f"{r['wall_time']:.1f}"})
    print(f"{len(rows)} points ({rep.wall_time:.0f} s) -> {CSV.relative_to(ROOT)}, {EXPORT.relative_to(ROOT)}")


def render(text: str) -> str:
    def sub(mo: re.Match) -> str:
        name = mo.group("name")
        if name not in GENERATORS:
            raise SystemExit(f"unknown robots-table block {name!r} (known: {', '.join(GENERATORS)})")
        return mo.group(1) + GENERATORS[name]() + mo.group(4)

    return BLOCK.sub(sub, text)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--compute", action="store_true", help="run the quick-budget searches again first (minutes)")
    ap.add_argument("--check", action="store_true", help="exit 1 if docs/robots.md is out of date")
    ap.add_argument("--workers", type=int, default=1, help="--compute: worker processes (default 1)")
    args = ap.parse_args(argv)
    if args.compute:
        compute(args.workers)
    text = DOC.read_text()
    new = render(text)
    if args.check:
        if new != text:
            print("out of date: docs/robots.md (python tools/robots_table.py)")
            return 1
        return 0
    if new != text:
        DOC.write_text(new)
        print("regenerated: docs/robots.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
