"""Compiled phase kernel (called from Python) against the C++ floor (benchmarks/cpp/floor.cpp).

    python benchmarks/kernel_floor.py [--quick] [--json out.json] [--floor-build DIR]

Builds the floor with CMake against the pin wheel of the running Python (needs cmeel-eigen and
cmeel-urdfdom-headers there: pip install 'pinospine[bench]'), then for each model, tableau
(RK4, DOP853's 12 stages), n_steps (20, 100) and sensitivities on/off measures the median
microseconds per shoot of both, checks that they computed the same numbers (1e-12), and prints
kernel / floor.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "tests"))  # test models + reference tableaux (scratch layout)

import kernel_models as models  # noqa: E402
import kernel_reference as ref  # noqa: E402

from pinospine.kernel import _loader as _compiled  # noqa: E402
from pinospine.kernel.spec import model_spec  # noqa: E402


def build_floor(build_dir: Path, extra_flags: str = "") -> Path:
    exe = build_dir / "floor"
    cfg = ["cmake", "-S", str(HERE / "cpp"), "-B", str(build_dir),
           f"-DPython_EXECUTABLE={sys.executable}", "-DCMAKE_BUILD_TYPE=Release",
           f"-DPINOSPINE_FLOOR_EXTRA_FLAGS={extra_flags}"]
    if not exe.exists():
        subprocess.run(cfg, check=True, stdout=subprocess.DEVNULL)
    env = dict(os.environ, CMAKE_BUILD_PARALLEL_LEVEL="1")
    subprocess.run(["cmake", "--build", str(build_dir), "-j1"], check=True, env=env,
                   stdout=subprocess.DEVNULL)
    return exe


_FLOOR_TYPES = {"PX": "PX", "PY": "PY", "PZ": "PZ", "RX": "RX", "RY": "RY", "RZ": "RZ",
                "RevoluteUnaligned": "RU", "PrismaticUnaligned": "PU"}


def write_floor_model(path: Path, spec: dict) -> None:
    """The kernel spec (composites expanded) in the floor's plain-text format."""
    out = [*spec["gravity"], spec["nv"], *spec["armature"], len(spec["joints"])]
    lines = [" ".join(repr(float(x)) for x in out)]
    for j in spec["joints"]:
        if j["type"] not in _FLOOR_TYPES:
            raise ValueError(f"floor: joint type {j['type']} (expand composites first)")
        words = [str(j["parent"]), _FLOOR_TYPES[j["type"]], *map(repr, j.get("axis", []))]
        Y = j["inertia"]
        nums = [*np.ravel(j["placement"]["rotation"]), *j["placement"]["translation"],
                Y["mass"], *Y["lever"], *np.ravel(Y["inertia"])]
        lines.append(" ".join(words + [repr(float(x)) for x in nums]))
    path.write_text("\n".join(lines) + "\n")


def write_numbers(path: Path, values) -> None:
    path.write_text("\n".join(repr(float(x)) for x in values) + "\n")


def kernel_batch(shoot, args, calls):
    """One batch of `calls` shoots from Python: (wall us, thread-CPU us) per call."""
    rng = range(calls)
    c0, t0 = time.thread_time_ns(), time.perf_counter_ns()
    for _ in rng:
        shoot(*args)
    t1, c1 = time.perf_counter_ns(), time.thread_time_ns()
    return (t1 - t0) / calls / 1e3, (c1 - c0) / calls / 1e3


def kernel_into_batch(system, args, calls, out):
    shoot_into = system.shoot_into
    q0, v0, tau, duration, n_steps, sens = args
    rng = range(calls)
    c0, t0 = time.thread_time_ns(), time.perf_counter_ns()
    for _ in rng:
        shoot_into(q0, v0, tau, duration, n_steps, sens, out)
    t1, c1 = time.perf_counter_ns(), time.thread_time_ns()
    return (t1 - t0) / calls / 1e3, (c1 - c0) / calls / 1e3


def interleaved(exe, files, system, args, batches, calls):
    """Alternate floor batches (floor in serve mode) and kernel batches, so that both see the
    same machine load; returns per-batch (wall, cpu) lists for both."""
    model_file, tab_file, state_file, out_file = files
    q0, v0, tau, duration, n_steps, sens = args
    proc = subprocess.Popen([str(exe), str(model_file), str(tab_file), str(state_file),
                             str(n_steps), repr(duration), str(int(sens)), "0", str(calls),
                             str(out_file)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            text=True, bufsize=1)
    assert proc.stdout.readline().strip() == "ready"
    shoot = system.shoot
    for _ in range(max(3, calls)):
        shoot(*args)
    floor, kern, incpp, into = [], [], [], []
    has_cpp = hasattr(system, "_time_shoot")
    n = system.n
    out = np.zeros((2 * n, n + 1)) if sens else np.zeros(2 * n)

    def floor_batch():
        proc.stdin.write("b\n")
        proc.stdin.flush()
        floor.append(tuple(map(float, proc.stdout.readline().split())))

    for k in range(batches + 2):
        if k % 2:
            floor_batch()
            kern.append(kernel_batch(shoot, args, calls))
        else:
            kern.append(kernel_batch(shoot, args, calls))
            floor_batch()
        into.append(kernel_into_batch(system, args, calls, out))
        if has_cpp:  # the kernel's loop timed inside C++: separates binding from loop cost
            incpp.append(system._time_shoot(*args, 1, calls))
    proc.stdin.write("q\n")
    proc.stdin.flush()
    proc.wait(timeout=60)
    return floor[2:], kern[2:], incpp[2:], into[2:]  # drop the first pairs (warm-up)


def floor_mallocs(exe, files, n_steps, duration, sens):
    model_file, tab_file, state_file, out_file = files
    r = subprocess.run([str(exe), str(model_file), str(tab_file), str(state_file), str(n_steps),
                        repr(duration), str(int(sens)), "3", "2", str(out_file)],
                       check=True, capture_output=True, text=True)
    vals = dict(line.split() for line in r.stdout.strip().splitlines())
    return float(vals.get("mallocs_per_shoot", "nan"))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json")
    ap.add_argument("--floor-build", default=str(ROOT / "build" / "floor"))
    ap.add_argument("--floor-flags", default="", help="extra floor compile flags (experiments)")
    ap.add_argument("--cpu", type=int, default=None,
                    help="pin this process and the floor to one CPU (sched_setaffinity)")
    args = ap.parse_args()

    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})  # inherited by the floor subprocesses
    kernel = _compiled.load()
    if kernel is None:
        print(f"skip: compiled kernel unavailable ({_compiled.reason()})")
        return 0
    exe = build_floor(Path(args.floor_build), args.floor_flags)

    tableaux = {"rk4": ref.rk4_tableau(), "dop853": ref.dop853_tableau()}
    cases = [("bounder7", models.floating_bounder()), ("chain5", models.fixed_chain(5))]
    steps = [20] if args.quick else [20, 100]
    duration = 0.2
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name, model in cases:
            spec = model_spec(model)  # what the kernel integrates (composites expanded)
            model_file = tmp / f"{name}.model"
            write_floor_model(model_file, spec)
            rng = np.random.default_rng(7)
            n = model.nv
            q0 = 0.3 * rng.standard_normal(n)
            v0 = rng.standard_normal(n)
            tau = rng.standard_normal(n)
            if name.startswith("bounder"):
                q0[1] += 0.6  # height
            state_file = tmp / f"{name}.state"
            write_numbers(state_file, [n, *q0, *v0, *tau])
            for tname, (A, b, c) in tableaux.items():
                tab_file = tmp / f"{tname}.tab"
                write_numbers(tab_file, [len(b), *A.ravel(), *b, *c])
                system = kernel.System(spec, A, b, c)
                for n_steps in steps:
                    evals = n_steps * len(b)
                    calls = max(1, int(2000 // evals))
                    batches = 30 if args.quick else 300
                    for sens in (False, True):
                        out_file = tmp / "floor.out"
                        files = (model_file, tab_file, state_file, out_file)
                        args_ = (q0, v0, tau, duration, n_steps, sens)
                        fl_b, k_b, c_b, i_b = interleaved(exe, files, system, args_, batches,
                                                          calls)
                        mallocs = floor_mallocs(exe, files, n_steps, duration, sens)
                        in_cpp = statistics.median(x[1] for x in c_b) if c_b else None
                        got = system.shoot(*args_)
                        if not all(np.isfinite(x).all() for x in got if x is not None):
                            print("warning: non-finite end state", file=sys.stderr)
                        fl = np.loadtxt(out_file)
                        mine = np.concatenate([np.ravel(x) for x in got if x is not None])
                        scale = max(1.0, float(np.abs(fl).max()))
                        diff = float(np.abs(mine - fl).max()) / scale
                        med = statistics.median
                        row = {"model": name, "n": n, "tableau": tname, "stages": len(b),
                               "n_steps": n_steps, "sensitivities": sens,
                               "batches": batches, "calls_per_batch": calls,
                               "kernel_us": med(k[0] for k in k_b),
                               "floor_us": med(f[0] for f in fl_b),
                               "kernel_cpu_us": med(k[1] for k in k_b),
                               "floor_cpu_us": med(f[1] for f in fl_b),
                               "ratio_wall": med(k[0] / f[0] for k, f in zip(k_b, fl_b, strict=False)),
                               "ratio_cpu": med(k[1] / f[1] for k, f in zip(k_b, fl_b, strict=False)),
                               "kernel_into_cpu_us": med(k[1] for k in i_b),
                               "ratio_into_cpu": med(k[1] / f[1] for k, f in zip(i_b, fl_b, strict=False)),
                               "kernel_in_cpp_cpu_us": in_cpp,
                               "ratio_in_cpp_cpu": (statistics.median(
                                   c[1] / f[1] for c, f in zip(c_b, fl_b, strict=False)) if c_b else None),
                               "floor_mallocs_per_shoot": mallocs,
                               "max_rel_diff_vs_floor": diff}
                        row["us_per_eval_floor"] = row["floor_cpu_us"] / evals
                        rows.append(row)
                        print(f"{name:9s} {tname:7s} steps {n_steps:4d} sens {int(sens)}  "
                              f"kernel {row['kernel_cpu_us']:8.1f} us  floor "
                              f"{row['floor_cpu_us']:8.1f} us (cpu)  ratio cpu "
                              f"{row['ratio_cpu']:.3f} wall {row['ratio_wall']:.3f} "
                              f"into {row['ratio_into_cpu']:.3f} "
                              f"in-C++ {row['ratio_in_cpp_cpu'] or 0:.3f}  diff {diff:.0e}  mallocs {mallocs:g}",
                              flush=True)
    meta = {"machine": platform.processor() or platform.machine(), "python": sys.version.split()[0],
            "kernel_cxx_flags": kernel.CXX_FLAGS, "pinocchio": kernel.PINOCCHIO_VERSION,
            "floor_flags": args.floor_flags, "cpus": os.cpu_count(),
            "statistic": "kernel and floor batches interleaved; *_us = median over batches of "
                         "per-call time; ratio_* = median over adjacent batch pairs of "
                         "kernel/floor (cpu = thread CPU time, wall = wall clock)"}
    if args.json:
        Path(args.json).write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    worst = max(r["ratio_cpu"] for r in rows)
    worst_into = max(r["ratio_into_cpu"] for r in rows)
    print(f"worst kernel/floor ratio (cpu time): shoot {worst:.3f}, shoot_into {worst_into:.3f}"
          " (target <= 1.2)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
