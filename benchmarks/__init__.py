"""The pinospine benchmark suite: ``python -m benchmarks [--quick] [--json out.json]``.

Run from the repository root. One run measures, on the current machine, medians over
repeats (``time.perf_counter``, after a warm-up):

``api``
    Every model API call next to the raw Pinocchio calls inside it, and the overhead ratio.
``hotpath``
    Per phase kind and model and per available kernel (``python`` always, ``compiled`` when
    ``pinospine.kernel.compiled`` imports): one shot (with and without sensitivities), one
    ``simulate_phase``, one cold and one warm ``solve_fixed_point``, the reference gait's five
    fixed points, and ``evaluate_gait`` at the reference points — wall time, Runge–Kutta steps,
    Pinocchio calls and the share of wall time spent inside compiled code.
``baseline``
    The thesis-style reference a user would otherwise write (SciPy ``solve_ivp`` RK45 on the
    model API dynamics with a forward-difference Newton) on the same problems; speedup ratio
    = baseline time / our time.
``floor``
    Our kernel against the C++ floor binary built from ``benchmarks/cpp/`` (skipped with a reason
    when it is not built).
``search``
    One ``search_gait`` point per model and kernel: evaluations per second and the share of its
    time in compiled code.
``sweep``
    ``sweep`` throughput with 1 and 2 local workers.
``native``
    A py-spy ``--native`` sampling breakdown of where the time goes (full runs, when py-spy is
    installed).

``python -m benchmarks.api_ab --against REV`` times the ``api`` rows of this checkout against
another revision's model API in one process. Diagnostics that are not rows live in ``tools/``
(``tools/kernel_mallocs.py``: heap allocations per compiled-kernel call).

See ``docs/performance.md`` for the method and the figures measured here.
"""

SCHEMA = "pinospine.benchmarks/1"
FAMILIES = ("api", "hotpath", "baseline", "floor", "search", "sweep", "native")
