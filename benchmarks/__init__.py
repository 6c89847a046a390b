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
    Our kernel against a C++ floor binary in ``benchmarks/cpp/`` (skipped with a reason when
    there is none).
``search``
    One ``search_gait`` point per model and kernel: evaluations per second (skipped while
    ``pinospine.search_gait`` does not exist).
``sweep``
    Sweep throughput with 1 and 2 local workers (skipped with a reason while
    ``pinospine.sweep`` does not exist).
``native``
    A py-spy ``--native`` sampling breakdown of where the Python kernel's time goes (full runs,
    when py-spy is installed).

See ``docs/performance.md`` for the method and the figures measured here.
"""

SCHEMA = "pinospine.benchmarks/1"
FAMILIES = ("api", "hotpath", "baseline", "floor", "search", "sweep", "native")
