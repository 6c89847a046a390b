"""Family ``native``: where the time goes, from py-spy's native stack samples.

For a few hot-path workloads (and one whole search point at the quick budget per model,
``search_gait``) a child process (``python -m benchmarks.native --worker ...``)
warms the workload up and then loops it inside :func:`_native_sample_loop` for a fixed time
while ``py-spy record --native --format raw`` samples it (``RATE`` = 25 Hz). Only samples whose
stack contains that loop are kept (imports and set-up are excluded).

The rate is low on purpose. Every native sample stops the process for a few milliseconds
(py-spy unwinds its native stack remotely; measured here ~3-4 ms a sample for these workloads),
and a process that is stopped hundreds of times a second runs on cold caches, which slows its
interpreter far more than its Eigen loops: measured on 2026-12-14, a quick search point ran 7x
slower under 250 Hz sampling (9.4 -> 64 s) and its interpreter share rose from ~11 % (20-100 Hz,
where the shares agree) to ~21 %; a warm evaluation ran 4x slower and its compiled share fell
from ~81 % to ~73 %. So the worker also runs the same loop unsampled, and each row reports the
``slowdown`` (time per call sampled / unsampled): above ``MAX_SLOWDOWN`` the row is marked as
perturbed. Each sample is attributed by its innermost frame:

``pinocchio``
    ``libpinocchio*``, the ``pinocchio_pywrap`` module, ``eigenpy``, ``boost_python``
    (the algorithms and their Python binding layer);
``numpy``
    ``_multiarray_umath``, ``_umath_linalg``, OpenBLAS (array creation, ufunc dispatch,
    small linear algebra);
``compiled_kernel``
    a pinospine extension module (the compiled kernel, when used; py-spy names it by its file
    name, ``_kernel.cpython-...so``: until 2026-12-13 its own frames, the Eigen code of the
    sensitivities and the Newton loop, were attributed to the interpreter above them);
``gc``
    CPython's cyclic garbage collector (any sample with a ``gc_collect*`` frame, whatever it
    frees);
``interpreter``
    a Python frame (bytecode evaluation) or the rest of ``libpython``;
``libc``
    libc / libm / libstdc++ frames are attributed to the nearest enclosing frame above.

``compiled`` = pinocchio + numpy + compiled_kernel: the sampled counterpart of the hotpath
rows' ``in_compiled`` (which counts Pinocchio calls only). py-spy must be installed
(``pip install py-spy``) and allowed to ptrace; otherwise the family is a ``skipped`` row.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

from .common import REPO, Row, Settings, skipped

WORKLOADS = (("rigid", "shoot_sens", "flight"), ("rigid", "shoot", "flight"), ("rigid", "simulate_phase", "flight"),
             ("rigid", "fp_cold", "rear_stance"), ("rigid", "evaluate_gait_warm", None),
             ("articulated", "evaluate_gait_warm", None), ("rigid", "evaluate_gait_warm_search", None),
             ("articulated", "evaluate_gait_warm_search", None), ("rigid", "search_gait", None),
             ("articulated", "search_gait", None))
MARKER = "_native_sample_loop"
RATE = 25  # samples per second (see the module docstring: higher rates perturb what they measure)
MAX_SLOWDOWN = 1.25  # a row whose loop ran slower than this under sampling is flagged (identical runs differ ~5-10 %)
CATEGORIES = ("pinocchio", "numpy", "compiled_kernel", "gc", "interpreter")
_LIB = re.compile(r"\(([^()]*)\)$")


def _category(frame: str) -> str | None:
    """Category of one py-spy frame, ``None`` for libc-like frames (attributed upwards)."""
    m = _LIB.search(frame)
    where = m.group(1) if m else ""
    low = where.lower()
    func = frame.split(" (")[0]
    if ".py:" in where or where.endswith(".py") or where.startswith("<frozen"):
        return "interpreter"
    if "pinocchio" in low or "eigenpy" in low or "boost_python" in low or "hpp-fcl" in low or "coal" in low:
        return "pinocchio"
    if "_multiarray_umath" in low or "_umath_linalg" in low or "openblas" in low or "numpy" in low:
        return "numpy"
    if "pinospine" in low or low.startswith("_kernel."):  # py-spy names an extension by its file name alone
        return "compiled_kernel"
    if "libpython" in low or "python3" in low:
        return "gc" if func.startswith("gc_") or "collect" in func else "interpreter"
    return None


def classify(raw_text: str) -> tuple[Counter, int]:
    """Sample counts per category of py-spy raw (collapsed-stack) output, loop samples only."""
    counts: Counter = Counter()
    total = 0
    for line in raw_text.splitlines():
        if not line.strip() or " " not in line:
            continue
        stack, n = line.rsplit(" ", 1)
        try:
            n = int(n)
        except ValueError:
            continue
        frames = stack.split(";")
        if not any(MARKER in f for f in frames):
            continue
        cat = "gc" if any(f.startswith("gc_collect") for f in frames) else None
        for frame in reversed(frames):
            if cat is not None:
                break
            cat = _category(frame)
        counts[cat or "interpreter"] += n
        total += n
    return counts, total


def _native_sample_loop(fn, seconds: float) -> tuple[int, float]:
    """Call ``fn`` for ``seconds``: ``(calls, elapsed s)``."""
    t0 = time.perf_counter()
    k = 0
    while time.perf_counter() - t0 < seconds:
        fn()
        k += 1
    return k, time.perf_counter() - t0


def _report(k: int, elapsed: float) -> None:
    print(f"{k} calls {elapsed / k:.9f} s/call")


def _per_call(text: str) -> float | None:
    """Seconds per call a worker printed (None when it printed none)."""
    for line in reversed(text.strip().splitlines()):
        parts = line.split()
        if len(parts) == 4 and parts[1] == "calls" and parts[3] == "s/call":
            try:
                return float(parts[2])
            except ValueError:
                return None
    return None


def worker(model: str, name: str, phase: str | None, seconds: float) -> int:
    from . import hotpath, problems

    ref = problems.reference(model)
    if name == "search_gait":  # one whole search point at the quick budget (longer than the sample time)
        import pinospine as ps

        def search():
            ps.search_gait(ref.model, ref.speed, ref.stride_frequency, budget="quick", rng=0, progress=False,
                            refine=False)

        ps.search_gait(ref.model, ref.speed, ref.stride_frequency, budget=4, rng=0, progress=False, refine=False)
        _report(*_native_sample_loop(search, seconds))
        return 0
    for wname, wphase, fn, _long, _info in hotpath.workloads(ref):
        if wname == name and wphase == phase:
            fn()
            fn()
            _report(*_native_sample_loop(fn, seconds))
            return 0
    print(f"no workload {name} {phase}", file=sys.stderr)
    return 2


def run(settings: Settings, kernel_names: dict, log=print) -> list[Row]:
    if settings.native_seconds <= 0:
        reason = "quick mode (run without --quick for the py-spy breakdown)"
        log(f"  native: skipped: {reason}")
        return [skipped("native", "py-spy", reason)]
    spy = shutil.which("py-spy") or (str(Path(sys.executable).parent / "py-spy")
                                     if (Path(sys.executable).parent / "py-spy").exists() else None)
    if spy is None:
        reason = "py-spy is not installed (pip install py-spy)"
        log(f"  native: skipped: {reason}")
        return [skipped("native", "py-spy", reason)]
    rows = []
    for model, name, phase in WORKLOADS:
        for kname in kernel_names.get(model, ["python"]):
            if name == "search_gait" and kname == "python":
                rows.append(skipped("native", name, "a Python-kernel search point under py-spy --native sampling "
                                    "outlasts the 2-minute limit (measured: >120 s, against ~14 s unsampled; its "
                                    "time per evaluation is in the search family)", model=model, kernel=kname))
                continue
            with tempfile.TemporaryDirectory(prefix="pinospine-native-") as tmp:
                out = Path(tmp) / "samples.txt"

                def work(seconds: float, model=model, name=name, phase=phase) -> list[str]:
                    return [sys.executable, "-m", "benchmarks.native", "--worker", "--model", model, "--name", name,
                            "--seconds", str(seconds), *(["--phase", phase] if phase else [])]

                cmd = [spy, "record", "--native", "--rate", str(RATE), "--format", "raw", "--output", str(out),
                       "--", *work(settings.native_seconds)]
                env = {**os.environ, "PINOSPINE_KERNEL": kname, "PINOSPINE_CACHE": tmp}
                try:
                    # the same loop unsampled first (its time per call is the perturbation's reference)
                    plain = subprocess.run(work(max(2.0, 0.5 * settings.native_seconds)), capture_output=True,
                                           text=True, timeout=settings.native_seconds + 120, cwd=str(REPO), env=env)
                    res = subprocess.run(cmd, capture_output=True, text=True, timeout=settings.native_seconds + 120,
                                         cwd=str(REPO), env=env)
                except (OSError, subprocess.SubprocessError) as exc:
                    rows.append(skipped("native", name, f"py-spy did not run: {exc}", model=model, phase=phase,
                                        kernel=kname))
                    continue
                text = out.read_text() if out.exists() else ""
            counts, total = classify(text)
            if res.returncode != 0 or total == 0:
                tail = " | ".join((res.stderr or res.stdout).strip().splitlines()[-2:])
                rows.append(skipped("native", name, f"py-spy produced no samples (exit {res.returncode}: {tail})",
                                    model=model, phase=phase, kernel=kname))
                continue
            shares = {k: v / total for k, v in counts.items()}
            compiled = sum(shares.get(k, 0.0) for k in ("pinocchio", "numpy", "compiled_kernel"))
            t_plain, t_sampled = _per_call(plain.stdout), _per_call(res.stdout)
            slowdown = t_sampled / t_plain if t_plain and t_sampled else None
            perturbed = slowdown is None or slowdown > MAX_SLOWDOWN
            notes = f"py-spy --native samples at {RATE} Hz"
            if perturbed:
                notes += (f"; PERTURBED: the loop ran {slowdown:.2f}x slower sampled than unsampled"
                          if slowdown is not None else "; perturbation unknown (no unsampled reference)")
            rows.append(Row("native", name, model=model, phase=phase, kernel=kname, ratio=compiled,
                            ratio_desc="sampled share in compiled code", notes=notes,
                            extra={"samples": total, "rate_hz": RATE, "slowdown": slowdown, "perturbed": perturbed,
                                   **{f"share_{k}": shares.get(k, 0.0) for k in CATEGORIES}}))
            slow = f"{slowdown:.2f}x" if slowdown is not None else "?"
            log(f"  native {model:11s} {kname:8s} {name:18s} {phase or '':12s} compiled {100 * compiled:.0f}% "
                f"(pinocchio {100 * shares.get('pinocchio', 0):.0f}%, numpy {100 * shares.get('numpy', 0):.0f}%, "
                f"gc {100 * shares.get('gc', 0):.0f}%, interpreter {100 * shares.get('interpreter', 0):.0f}%; "
                f"{total} samples, sampled/unsampled {slow}{' PERTURBED' if perturbed else ''})")
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="py-spy worker for the native family")
    ap.add_argument("--worker", action="store_true", required=True)
    ap.add_argument("--model", required=True)
    ap.add_argument("--name", required=True)
    ap.add_argument("--phase", default=None)
    ap.add_argument("--seconds", type=float, default=4.0)
    a = ap.parse_args(argv)
    return worker(a.model, a.name, a.phase, a.seconds)


if __name__ == "__main__":
    sys.exit(main())
