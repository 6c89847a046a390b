"""Shared machinery: timing, result rows, machine description, run settings."""

from __future__ import annotations

import gc
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Settings:
    """How hard to measure.

    Attributes
    ----------
    quick : bool
        The ``--quick`` preset (under a minute on a 2-core machine).
    repeats : int
        Timed samples per short row (median over them).
    long_repeats : int
        Timed samples per row that takes more than ~50 ms a call.
    sample_time : float
        Short calls are repeated in a loop until one sample lasts about this long (s).
    baseline_repeats : int
        Samples of each SciPy baseline solve (they take 0.1-0.5 s each).
    native_seconds : float
        py-spy sampling time per profiled workload (0: skip the native family).
    """

    quick: bool
    repeats: int
    long_repeats: int
    sample_time: float
    baseline_repeats: int
    native_seconds: float

    @classmethod
    def preset(cls, quick: bool) -> Settings:
        if quick:
            return cls(True, repeats=5, long_repeats=3, sample_time=0.01, baseline_repeats=1, native_seconds=0.0)
        return cls(False, repeats=15, long_repeats=7, sample_time=0.02, baseline_repeats=3, native_seconds=8.0)


@dataclass(frozen=True)
class Timing:
    """Per-call statistics of a timed callable (seconds)."""

    median: float
    minimum: float
    maximum: float
    samples: int
    inner: int

    def to_dict(self) -> dict:
        return asdict(self)


_EMPTY = None


def empty_loop_cost() -> float:
    """Cost (s) of one iteration of the timing loop around a no-op call; subtracted from samples."""
    global _EMPTY
    if _EMPTY is None:
        def noop():
            return None

        n = 20000
        best = math.inf
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(n):
                noop()
            best = min(best, (time.perf_counter() - t0) / n)
        _EMPTY = best
    return _EMPTY


def measure(fn, repeats: int, sample_time: float = 0.0, warmup: int = 1) -> Timing:
    """Median per-call wall time of ``fn()``.

    ``warmup`` untimed calls first; then ``repeats`` samples, each a loop of ``inner`` calls
    where ``inner`` is chosen from one pilot call so that a sample lasts about
    ``sample_time`` (1 for slow calls). The loop's own per-iteration cost (calling a no-op
    Python function) is subtracted for loops of more than one call. The garbage collector
    stays enabled, as in real use.
    """
    for _ in range(max(0, warmup)):
        fn()
    t0 = time.perf_counter()
    fn()
    pilot = time.perf_counter() - t0
    inner = max(1, int(sample_time / pilot)) if sample_time > 0 and pilot > 0 else 1
    inner = min(inner, 100000)
    loop = empty_loop_cost() if inner > 1 else 0.0
    samples = []
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        samples.append(max((time.perf_counter() - t0) / inner - loop, 0.0))
    return Timing(statistics.median(samples), min(samples), max(samples), len(samples), inner)


def unit_of(seconds: float | None) -> tuple[float | None, str]:
    """``(value, unit)`` with the unit chosen for readability: µs below 1 ms, ms below 10 s."""
    if seconds is None or not math.isfinite(seconds):
        return seconds, "s"
    if seconds < 1e-3:
        return seconds * 1e6, "us"
    if seconds < 10.0:
        return seconds * 1e3, "ms"
    return seconds, "s"


@dataclass
class Row:
    """One benchmark result.

    Attributes
    ----------
    family : str
        ``api``, ``hotpath``, ``baseline``, ``floor``, ``search``, ``sweep`` or ``native``.
    name : str
        What was measured, e.g. ``fp_cold`` or ``mass_matrix``.
    model, phase, kernel : str or None
        Where it applies (``None``: not applicable).
    seconds : float or None
        The median (s); ``None`` for a skipped or failed row.
    ratio : float or None
        The family's ratio (see ``ratio_desc``).
    ratio_desc : str
        What ``ratio`` is, e.g. ``"api / raw"`` or ``"baseline / ours"``.
    status : str
        ``ok``, ``skipped`` or ``error``.
    notes : str
        Free text: the reason for a skip, what the raw calls are, residuals reached, ...
    extra : dict
        Row-specific numbers (steps, calls, shares, the timing statistics, ...).
    """

    family: str
    name: str
    model: str | None = None
    phase: str | None = None
    kernel: str | None = None
    seconds: float | None = None
    ratio: float | None = None
    ratio_desc: str = ""
    status: str = "ok"
    notes: str = ""
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        value, unit = unit_of(self.seconds)
        d = {"family": self.family, "name": self.name, "model": self.model, "phase": self.phase,
             "kernel": self.kernel, "median": _clean(value), "unit": unit, "median_s": _clean(self.seconds),
             "ratio": _clean(self.ratio), "ratio_desc": self.ratio_desc, "status": self.status,
             "notes": self.notes}
        d.update({k: _clean(v) for k, v in self.extra.items()})
        return d


def _clean(v):
    """JSON-safe value (NaN and infinities become None; tuples become lists; recursive)."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_clean(x) for x in v]
    if hasattr(v, "item") and callable(v.item):  # numpy scalar
        return _clean(v.item())
    return v


def skipped(family: str, name: str, reason: str, **kw) -> Row:
    return Row(family, name, status="skipped", notes=f"skipped: {reason}", **kw)


def errored(family: str, name: str, exc: BaseException, **kw) -> Row:
    return Row(family, name, status="error", notes=f"error: {type(exc).__name__}: {exc}", **kw)


# ------------------------------------------------------------------------------ machine
def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _cpu_mhz() -> float | None:
    try:
        vals = [float(line.split(":", 1)[1]) for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.lower().startswith("cpu mhz")]
        return statistics.median(vals) if vals else None
    except (OSError, ValueError):
        return None


def _version(dist: str) -> str | None:
    from importlib import metadata

    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def _git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=10)
        return out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def machine_info() -> dict:
    """CPU model, cores, load, interpreter and library versions of this run."""
    import numpy
    import pinocchio
    import scipy

    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        affinity = os.cpu_count()
    try:
        load = list(os.getloadavg())
    except OSError:  # pragma: no cover
        load = None
    return {
        "cpu_model": _cpu_model(), "cpu_mhz": _cpu_mhz(), "cores": os.cpu_count(), "cores_usable": affinity,
        "load_average_at_start": load, "platform": platform.platform(), "python": sys.version.split()[0],
        "python_implementation": platform.python_implementation(), "pin": pinocchio.__version__,
        "numpy": numpy.__version__, "scipy": scipy.__version__, "pinospine": _version("pinospine"),
        "git_commit": _git_commit(), "gc_enabled": gc.isenabled(),
        "affinity": sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
    }
