"""The compiled kernel A/B: this installation's ``pinospine._kernel`` against another build of it.

``python -m benchmarks.kernel_ab --other PATH/_kernel.cpython-*.so [--rounds N]`` times, in
child processes that alternate between the two kernels (after one uncounted warm-up child; the
order within a round alternates too), the
warm ``evaluate_gait`` of each built-in model's seeded quick-search gait (LEGACY, 7.5 m/s, the
reference stride frequency; 150 calls after 20, median) and a 150-evaluation search; the other
kernel is loaded as ``pinospine._kernel`` before pinospine is imported, so everything else is
this checkout's code. Each row is the median over rounds of the other/installed ratio within a
round. The other build comes from ``pip wheel . --no-deps`` in a checkout of the revision to
compare (the ``.so`` inside the wheel). Every child also prints the seeded search's CoT, which
must be the same for both kernels.
"""

from __future__ import annotations

import argparse
import ast
import statistics
import subprocess
import sys

CHILD = r'''
import importlib.machinery, importlib.util, statistics, sys, time
path = sys.argv[1]
import pinocchio  # noqa: F401  (the kernel resolves libpinocchio through it)
if path != "installed":
    loader = importlib.machinery.ExtensionFileLoader("pinospine._kernel", path)
    spec = importlib.util.spec_from_file_location("pinospine._kernel", path, loader=loader)
    mod = importlib.util.module_from_spec(spec)
    loader.exec_module(mod)
    sys.modules["pinospine._kernel"] = mod
import pinospine as ps
from pinospine.formulation import LEGACY
from pinospine.kernel import _loader
assert _loader.load() is not None
out = {}
for model, sf in (("rigid", 1.5), ("articulated", 3.0)):
    m = ps.load_model(model)
    r = ps.search_gait(model, 7.5, sf, budget="quick", rng=0, progress=False, formulation=LEGACY,
                       refine=False)
    table = ps.FixedPointTable(None)
    for _ in range(20):
        ps.evaluate_gait(m, 7.5, sf, r.x, table=table, formulation=LEGACY)
    ts = []
    for _ in range(150):
        t0 = time.perf_counter()
        ps.evaluate_gait(m, 7.5, sf, r.x, table=table, formulation=LEGACY)
        ts.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    ps.search_gait(model, 7.5, sf, budget=150, rng=1, progress=False, formulation=LEGACY, refine=False)
    out[model] = (statistics.median(ts), time.perf_counter() - t0, r.best.cost_of_transport)
print(repr(out))
'''


def _child(path: str) -> dict:
    res = subprocess.run([sys.executable, "-c", CHILD, path], capture_output=True, text=True, check=True)
    return ast.literal_eval(res.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.kernel_ab", description=__doc__.splitlines()[0])
    ap.add_argument("--other", required=True, help="the other build's _kernel .so")
    ap.add_argument("--rounds", type=int, default=3, help="alternations (default 3)")
    args = ap.parse_args(argv)
    ratios: dict[tuple[str, str], list[float]] = {}
    _child("installed")  # a first child warms the file cache and the CPU frequency: not counted
    for k in range(args.rounds):
        if k % 2 == 0:  # (the order alternates, so that a drift over the run cancels)
            a, b = _child("installed"), _child(args.other)
        else:
            b, a = _child(args.other), _child("installed")
        for model in a:
            if a[model][2] != b[model][2]:
                raise SystemExit(f"{model}: the kernels give different seeded results: {a[model][2]!r} {b[model][2]!r}")
            for i, row in enumerate(("evaluate_gait_warm", "search_150")):
                ratios.setdefault((model, row), []).append(b[model][i] / a[model][i])
                print(f"{model:12s} {row:20s} installed {a[model][i] * 1e3:9.2f} ms  other {b[model][i] * 1e3:9.2f} ms")
    print("\nother / installed (median over rounds):")
    for (model, row), rs in ratios.items():
        print(f"{model:12s} {row:20s} {statistics.median(rs):.3f}  (rounds: {', '.join(f'{r:.3f}' for r in rs)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
