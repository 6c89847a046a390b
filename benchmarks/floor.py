"""Family ``floor``: our kernel against a plain C++ program doing the same shots.

The suite never compiles anything: it runs a floor binary built from ``benchmarks/cpp/``
(docs/performance.md, "Building the C++ floor"), in order ``$PINOSPINE_FLOOR``, then
``build/floor/floor`` (the build folder ``benchmarks/cpp/CMakeLists.txt`` names). Without one
the family is one ``skipped`` row saying why and how to build it.

Protocol: the command line of ``benchmarks/cpp/floor.cpp``::

    floor MODEL TABLEAU STATE N_STEPS DURATION SENS BATCHES CALLS OUT

``MODEL`` a text model — gravity (linear 3, angular 3), nv, armature (nv), njoints - 1, then
per joint: parent, type (``PX PY PZ RX RY RZ``, or ``RU`` / ``PU`` followed by the axis),
placement rotation (9, row-major), translation (3), mass, lever (3), rotational inertia (9) —
written here from the exact ``pinocchio.Model`` the kernel integrates (the flight model or a
stance tree); ``TABLEAU`` ``s, A (s*s, row-major), b, c``; ``STATE`` ``n, q0, v0, tau`` in the
system's coordinates. It prints ``median_us X`` (median over ``BATCHES`` of the per-call time of
``CALLS`` shots), optionally ``min_us`` and ``mallocs_per_shoot``, and writes ``q1, v1`` (and
the sensitivities) to ``OUT``.

Rows: one per (model, phase kind, with/without sensitivities, our kernel), on the same shot
as the hotpath ``shoot_sens`` / ``shoot`` rows (the reference stride's phase at its default
step count). Our shot is re-timed right after each floor run (same statistic: median over
samples), in 1 round with ``--quick`` and 3 alternating rounds otherwise; ``ratio`` = the
smaller of our round medians / the smaller of the floor's (the least disturbed round of each,
which matters on a shared machine). ``max_dq1`` compares the floor's end configuration with the
Python kernel's, ``max_dq1_this_kernel`` with the row's kernel's (0 for the compiled kernel: the
same code).
"""

from __future__ import annotations

import os
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from pinospine.phases import engine

from .common import REPO, Row, Settings, errored, measure, skipped
from .problems import PHASE_ORDER, kernel_for, systems_of

DEFAULT_BUILD = REPO / "build" / "floor" / "floor"
_TYPES = {"JointModelPX": "PX", "JointModelPY": "PY", "JointModelPZ": "PZ", "JointModelRX": "RX",
          "JointModelRY": "RY", "JointModelRZ": "RZ"}
_UNALIGNED = {"JointModelRevoluteUnaligned": "RU", "JointModelPrismaticUnaligned": "PU"}


def find_binary() -> tuple[Path | None, str]:
    """``(path, "")`` of the floor binary, or ``(None, reason)``."""
    env = os.environ.get("PINOSPINE_FLOOR")
    if env:
        p = Path(env)
        if p.is_file() and os.access(p, os.X_OK):
            return p, ""
        return None, f"$PINOSPINE_FLOOR={env} is not an executable file"
    if DEFAULT_BUILD.is_file() and os.access(DEFAULT_BUILD, os.X_OK):
        return DEFAULT_BUILD, ""
    return None, ("no built floor binary at build/floor/floor (build it from benchmarks/cpp/ with "
                  "`pip install '.[bench]'` (cmeel-eigen, cmeel-urdfdom-headers: pinocchio's CMake config "
                  "needs them) then `cmake -S benchmarks/cpp -B build/floor -DPython_EXECUTABLE=$(which python) "
                  "&& cmake --build build/floor -j1`, or point $PINOSPINE_FLOOR at one; the suite does not compile)")


def _r(x) -> str:
    return repr(float(x))


def write_model(path: Path, model) -> None:
    """``model`` (every joint 1-DoF) in the floor's text format (module docstring)."""
    head = [*model.gravity.linear, *model.gravity.angular, model.nv, *model.armature, model.njoints - 1]
    lines = [" ".join(_r(x) for x in head)]
    for i in range(1, model.njoints):
        jm = model.joints[i]
        short = jm.shortname()
        if short in _TYPES:
            words = [str(int(model.parents[i])), _TYPES[short]]
        elif short in _UNALIGNED:
            words = [str(int(model.parents[i])), _UNALIGNED[short], *map(_r, jm.extract().axis)]
        else:
            raise ValueError(f"joint {model.names[i]!r} is a {short}; the floor reads 1-DoF joints only")
        M = model.jointPlacements[i]
        Y = model.inertias[i]
        nums = [*np.ravel(M.rotation), *M.translation, Y.mass, *Y.lever, *np.ravel(Y.inertia)]
        lines.append(" ".join(words + [_r(x) for x in nums]))
    path.write_text("\n".join(lines) + "\n")


def _numbers(path: Path, values) -> None:
    path.write_text("\n".join(_r(x) for x in values) + "\n")


def _run_case(binary: Path, work: Path, model_file: Path, tab_file: Path, p, sens: bool, settings: Settings,
              evals: int) -> tuple[float, dict]:
    state = work / "state.txt"
    _numbers(state, [len(p.sys_q0), *p.sys_q0, *p.sys_v0, *np.asarray(p.tau)])
    out = work / "floor.out"
    calls = max(1, 2000 // max(evals, 1))
    batches = 15 if settings.quick else 40
    res = subprocess.run([str(binary), str(model_file), str(tab_file), str(state), str(p.n_steps), _r(p.duration),
                          str(int(sens)), str(batches), str(calls), str(out)], capture_output=True, text=True,
                         timeout=300, cwd=str(binary.parent))
    if res.returncode != 0:
        tail = " | ".join((res.stderr or res.stdout).strip().splitlines()[-2:])
        raise RuntimeError(f"{binary.name} exited with {res.returncode}: {tail}")
    vals = {}
    for line in res.stdout.splitlines():
        parts = line.split()
        if len(parts) == 2:
            try:
                vals[parts[0]] = float(parts[1])
            except ValueError:
                pass
    if "median_us" not in vals:
        raise RuntimeError(f"{binary.name} printed no 'median_us' line: {res.stdout.strip()[:200]!r}")
    q1 = np.loadtxt(out)[: len(p.sys_q0)] if out.exists() else None
    return vals["median_us"] * 1e-6, {"q1": q1, "mallocs_per_shoot": vals.get("mallocs_per_shoot"),
                                      "floor_min_s": vals["min_us"] * 1e-6 if "min_us" in vals else None,
                                      "calls": calls, "batches": batches}


def run(refs, ours: dict, kernel_names: dict, settings: Settings, log=print) -> list[Row]:
    """Rows of the ``floor`` family (one ``skipped`` row when there is no binary)."""
    binary, reason = find_binary()
    if binary is None:
        log(f"  floor: skipped: {reason}")
        return [skipped("floor", "cpp_floor", reason)]
    shown = binary.relative_to(REPO) if binary.is_relative_to(REPO) else binary
    rows = []
    with tempfile.TemporaryDirectory(prefix="pinospine-floor-") as tmp:
        work = Path(tmp)
        for ref in refs:
            m = ref.model
            method = engine(m).method
            tab_file = work / "tableau.txt"
            _numbers(tab_file, [method.stages, *np.ravel(method.A), *method.b, *method.c])
            systems = systems_of(m)
            for kind in PHASE_ORDER:
                p = ref.by_kind(kind)
                model_file = work / f"{m.name}-{kind}.model"
                for sens in (True, False):
                    name = "shoot_sens" if sens else "shoot"
                    try:
                        if not model_file.exists():
                            write_model(model_file, systems[kind])
                        kernels = {k: kernel_for(m, k) for k in kernel_names[m.name]}
                        floor_t, our_t = [], {k: [] for k in kernels}
                        for _ in range(1 if settings.quick else 3):
                            t_floor, info = _run_case(binary, work, model_file, tab_file, p, sens, settings,
                                                      p.n_steps * method.stages)
                            floor_t.append(t_floor)
                            for kname, kern in kernels.items():
                                def shot(kern=kern, sens=sens, kind=kind, p=p):
                                    return kern.shoot(kind, p.sys_q0, p.sys_v0, p.tau, p.duration, p.n_steps, sens)
                                our_t[kname].append(measure(shot, settings.repeats, settings.sample_time).median)
                        shot1 = kernel_for(m, "python").shoot(kind, p.sys_q0, p.sys_v0, p.tau, p.duration,
                                                              p.n_steps, False)
                        dq = float(np.max(np.abs(info["q1"] - shot1.q1))) if info["q1"] is not None else None
                        dq_own = {kname: float(np.max(np.abs(info["q1"] - kern.shoot(
                            kind, p.sys_q0, p.sys_v0, p.tau, p.duration, p.n_steps, sens).q1)))
                            if info["q1"] is not None else None for kname, kern in kernels.items()}
                    except Exception as exc:
                        rows.append(errored("floor", name, exc, model=m.name, phase=kind))
                        continue
                    t_floor = min(floor_t)
                    for kname in kernels:
                        our = min(our_t[kname])
                        rows.append(Row("floor", name, model=m.name, phase=kind, kernel=kname, seconds=t_floor,
                                        ratio=our / t_floor if t_floor > 0 else None,
                                        ratio_desc="ours / floor", notes=f"floor binary {shown}",
                                        extra={"ours_s": our, "floor_s": t_floor, "floor_rounds_s": floor_t,
                                               "ours_rounds_s": our_t[kname],
                                               "ours_hotpath_s": ours.get((m.name, name, kind, kname)),
                                               "max_dq1": dq, "max_dq1_this_kernel": dq_own[kname],
                                               "n_steps": p.n_steps,
                                               "floor_min_s": info["floor_min_s"],
                                               "floor_mallocs_per_shoot": info["mallocs_per_shoot"]}))
                    log(f"  floor {m.name:11s} {name:10s} {kind:12s} {t_floor * 1e6:9.1f} us  |dq1| {dq}")
    if not rows:
        rows.append(skipped("floor", "cpp_floor", f"{shown} produced no results"))
    return rows
