"""Where a row's wall time goes: time inside compiled code, by two in-process methods.

Why not cProfile alone
----------------------
cProfile only sees C functions of the ``builtin_function_or_method`` type. Pinocchio's
Boost.Python functions (``pin.aba``, ``pin.computeABADerivatives``, ...) are
``Boost.Python.function`` objects, a nanobind extension's functions are ``nb_func`` objects,
and numpy's operators (``+``, ``@``, indexing) and direct ufunc calls are not function calls
at all: none of them emits a profiler event, so their time is charged to the *calling Python
frame*. Measured here: a cProfile of a warm ``evaluate_gait`` lists no Pinocchio function and
charges 63 % of the time to ``PythonKernel._steps``, which spends most of it inside ABA
derivatives and numpy. The share of cProfile time in "builtins" is therefore not the share of
time in compiled code.

Method 1 — instrumented (``in_compiled``)
    During one extra, untimed run every ``Boost.Python.function`` in the ``pinocchio``
    namespace (pinospine calls them all as ``pin.<name>``) is replaced by a wrapper that adds
    ``perf_counter()`` differences around the real call (nested calls counted once; the
    wrapper's own in-interval cost, calibrated on a trivial builtin, subtracted). For a
    compiled kernel, the time inside its ``shoot`` / ``flow`` / ``trajectory`` / ``newton`` /
    ``samples`` / ``jumps`` calls is
    added (through a proxy). ``in_compiled`` = that time / the same run's wall time less the
    wrappers' calibrated cost (median of 3 runs for short rows). This
    is a *lower bound*: attribute reads that convert Pinocchio data to numpy
    (``data.ddq_dq``, ``data.oMi[i]``) and every numpy operation count as "outside".

Method 2 — cProfile (``numpy_c_visible``, ``python_frames``)
    One extra cProfile run; the share of profiled time in numpy's C functions that cProfile
    can see (``ndarray`` methods, ``ufunc.reduce``, ``numpy.linalg``'s C core, ...) — also a
    lower bound, since operators are invisible — and the top Python frames by own time (which
    include the invisible Pinocchio and numpy operator time).

The ``native`` family (:mod:`benchmarks.native`) samples the real native stacks with py-spy
and is the reference for the split between Pinocchio, numpy and the interpreter.
"""

from __future__ import annotations

import cProfile
import pstats
import time
from collections import Counter

import pinocchio as pin

_PC = time.perf_counter


class _State:
    def __init__(self):
        self.depth = 0
        self.seconds = 0.0
        self.calls = 0
        self.by_name: Counter = Counter()


def _is_boost_function(obj) -> bool:
    t = type(obj)
    return t.__name__ == "function" and t.__module__ == "Boost.Python"


def _wrap(f, name: str, state: _State):
    def wrapper(*args, **kwargs):
        if state.depth:
            return f(*args, **kwargs)
        state.depth = 1
        t0 = _PC()
        try:
            return f(*args, **kwargs)
        finally:
            state.seconds += _PC() - t0
            state.depth = 0
            state.calls += 1
            state.by_name[name] += 1

    wrapper.__wrapped__ = f
    return wrapper


_CALIBRATION: tuple[float, float] | None = None


def wrapper_cost() -> tuple[float, float]:
    """``(inside, total)``: seconds a wrapper adds inside its measured interval, and in all, per call.

    Calibrated on ``abs(0)`` (best of 5 loops of 20,000 calls): ``inside`` is the measured
    interval of the wrapped trivial call, ``total`` the wrapped call's cost minus the bare call's.
    """
    global _CALIBRATION
    if _CALIBRATION is None:
        st = _State()
        w = _wrap(abs, "abs", st)
        n = 20000
        inside = wrapped = bare = float("inf")
        for _ in range(5):
            st.seconds = 0.0
            t0 = _PC()
            for _ in range(n):
                w(0)
            t1 = _PC()
            for _ in range(n):
                abs(0)
            t2 = _PC()
            inside = min(inside, st.seconds / n)
            wrapped = min(wrapped, (t1 - t0) / n)
            bare = min(bare, (t2 - t1) / n)
        _CALIBRATION = (inside, max(wrapped - bare, 0.0))
    return _CALIBRATION


def _count(f, name: str, counts: Counter):
    def wrapper(*args, **kwargs):
        counts[name] += 1
        return f(*args, **kwargs)

    return wrapper


class _KernelProxy:
    """Forwards everything to a kernel and counts its entry-point calls; with ``timed``, also
    times them as compiled code (a compiled kernel)."""

    def __init__(self, kernel, state: _State, timed: bool):
        object.__setattr__(self, "_k", kernel)
        object.__setattr__(self, "_st", state)
        object.__setattr__(self, "entry_calls", Counter())
        for meth in ("shoot", "flow", "trajectory", "newton", "samples", "jumps"):
            f = getattr(kernel, meth)
            if timed:
                f = _wrap(f, f"kernel.{meth}", state)
            object.__setattr__(self, meth, _count(f, meth, self.entry_calls))

    def __getattr__(self, name):
        return getattr(object.__getattribute__(self, "_k"), name)

    def __setattr__(self, name, value):
        setattr(object.__getattribute__(self, "_k"), name, value)


def is_compiled_kernel(kernel) -> bool:
    return kernel.name != "python"


def time_in_compiled(fn, m, kernel, inner: int = 1) -> dict:
    """Run ``fn()`` ``inner`` times with Pinocchio (and a compiled kernel) instrumented.

    Returns
    -------
    dict
        Per call of ``fn``: ``seconds`` inside compiled code, ``pinocchio_calls`` (every
        Pinocchio function call, not only the kernel's dynamics calls), kernel entry-point calls
        (``shoot``, ``flow``, ``trajectory``, ``newton``, ``samples``, ``jumps``), ``wall`` of the
        instrumented run; ``share`` of compiled time, and the five most called Pinocchio functions.
    """
    from .problems import use_kernel

    st = _State()
    saved = {}
    for name, obj in vars(pin).items():
        if _is_boost_function(obj):
            saved[name] = obj
    try:
        for name, obj in saved.items():
            setattr(pin, name, _wrap(obj, name, st))
        k = _KernelProxy(kernel, st, timed=is_compiled_kernel(kernel))
        with use_kernel(m, k):
            t0 = _PC()
            for _ in range(inner):
                fn()
            wall = _PC() - t0
    finally:
        for name, obj in saved.items():
            setattr(pin, name, obj)
    c_in, c_tot = wrapper_cost()
    inside = max(st.seconds - st.calls * c_in, 0.0)
    corrected = max(wall - st.calls * c_tot, inside)
    kernel_calls = sum(v for k, v in st.by_name.items() if k.startswith("kernel."))
    top = [(name, count / inner) for name, count in st.by_name.most_common(5)]
    return {"seconds": inside / inner, "pinocchio_calls": (st.calls - kernel_calls) / inner,
            "kernel_entry": {name: c / inner for name, c in k.entry_calls.items()}, "wall": wall / inner,
            "share": inside / corrected if corrected > 0 else None, "top": top}


def _classify(func: str) -> str:
    low = func.lower()
    if "numpy" in low or "ndarray" in low or "ufunc" in low or "_umath_linalg" in low:
        return "numpy"
    if "pinocchio" in low or "boost" in low:
        return "pinocchio"
    if "pinospine" in low:
        return "compiled_kernel"
    return "builtins"


def profile_shares(fn, m, kernel, top: int = 4) -> dict:
    """cProfile one run of ``fn()``: shares of profiled own-time by kind, and the top Python frames."""
    from .problems import use_kernel

    prof = cProfile.Profile()
    with use_kernel(m, kernel):
        prof.enable()
        try:
            fn()
        finally:
            prof.disable()
    stats = pstats.Stats(prof).stats
    total = 0.0
    kinds: Counter = Counter()
    frames: Counter = Counter()
    for (filename, line, func), (_cc, _nc, tt, _ct, _callers) in stats.items():
        total += tt
        if filename == "~":
            kinds[_classify(func)] += tt
        else:
            kinds["python"] += tt
            short = filename.replace("\\", "/").split("/src/")[-1].split("site-packages/")[-1]
            frames[f"{short}:{line}({func})"] += tt
    if total <= 0:
        return {"numpy_c_visible": None, "python_frames": None, "profile_top": []}
    return {"numpy_c_visible": kinds["numpy"] / total, "python_frames": kinds["python"] / total,
            "other_builtins": kinds["builtins"] / total,
            "profile_top": [(name, tt / total) for name, tt in frames.most_common(top)]}


def compiled_shares(fn, m, kernel, wall: float, runs: int = 3, sample_time: float = 0.02) -> dict:
    """Both methods for one row; ``wall`` is the row's median (uninstrumented) wall time.

    ``in_compiled`` is the median over ``runs`` instrumented samples (each looping ``fn`` for
    about ``sample_time`` s) of the time inside compiled code over that sample's own wall time
    less the wrappers' calibrated cost, so that load drifting between the timed and the
    instrumented runs does not bias it; ``in_compiled_vs_median`` divides by the row's median
    instead.
    """
    inner = max(1, int(sample_time / wall)) if wall > 0 else 1
    insts = [time_in_compiled(fn, m, kernel, inner) for _ in range(max(1, runs))]
    insts.sort(key=lambda d: d["share"] if d["share"] is not None else 0.0)
    inst = insts[len(insts) // 2]
    out = {"in_compiled": inst["share"],
           "in_compiled_vs_median": min(inst["seconds"] / wall, 1.0) if wall > 0 else None,
           "in_compiled_samples": [d["share"] for d in insts],
           "compiled_s": inst["seconds"], "pinocchio_calls_all": inst["pinocchio_calls"],
           "kernel_entry_calls": inst["kernel_entry"], "instrumented_wall_s": inst["wall"],
           "pinocchio_top": inst["top"]}
    out.update(profile_shares(fn, m, kernel))
    return out
