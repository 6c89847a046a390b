"""The stride gradients A/B: this checkout's ``stride_gradients`` against another revision's, in one process.

``python -m benchmarks.gradients_ab --against REV [--rounds N]`` loads revision ``REV``'s
derivative modules (``geometry_derivatives``, ``transition_derivatives``, ``phase_derivatives``,
``stride_gradients``) as a second set of modules on this checkout's others, and at each built-in
model's reference stride (warm, one sample per step) times both ``stride_gradients`` in turn
(thread CPU time, six calls a sample), ``N`` rounds; the ratio is the median over rounds of the
ratio within a round. It also reports the largest difference between the two revisions' gradients
(relative to each entry's largest value), which must be at rounding level.
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import subprocess
import sys
import time

import numpy as np

import pinospine as ps

from .common import REPO
from .problems import reference

_MODULES = ("geometry_derivatives", "transition_derivatives", "phase_derivatives", "stride_gradients")


def load_at(rev: str):
    """Revision ``rev``'s ``stride_gradients`` function, over its own derivative modules."""
    for name in _MODULES:
        src = subprocess.run(["git", "show", f"{rev}:src/pinospine/{name}.py"], cwd=REPO, check=True,
                             capture_output=True, text=True).stdout
        for other in _MODULES:
            src = src.replace(f"from .{other} import", f"from ._ab_{other} import")
        full = f"pinospine._ab_{name}"
        module = importlib.util.module_from_spec(importlib.util.spec_from_loader(full, loader=None))
        module.__package__ = "pinospine"
        sys.modules[full] = module  # before exec: its dataclasses look their module up
        exec(compile(src, f"<{rev}:src/pinospine/{name}.py>", "exec"), module.__dict__)
    return sys.modules["pinospine._ab_stride_gradients"].stride_gradients


def rows(rev: str, rounds: int = 15) -> list[dict]:
    from pinospine.fixed_point_table import FixedPointTable
    from pinospine.stride_gradients import stride_gradients as new

    old = load_at(rev)
    out = []
    for name in ("rigid", "articulated"):
        ref = reference(name)
        m = ref.model
        # (the actuator work, which revisions before the absolute power know too)
        g = ps.evaluate_gait(m, ref.speed, ref.stride_frequency, ref.x, table=FixedPointTable(None), samples_per_step=1,
                             cost="actuator_work")
        a, b = old(m, g), new(m, g)
        worst = max(float(np.max(np.abs(a[k] - b[k])) / max(1e-12, float(np.max(np.abs(a[k]))))) for k in a)
        ratios, t_old, t_new = [], [], []
        for _ in range(rounds):
            t = {}
            for label, f in (("old", old), ("new", new)):
                t0 = time.thread_time()
                for _ in range(6):
                    f(m, g)
                t[label] = (time.thread_time() - t0) / 6
            ratios.append(t["new"] / t["old"])
            t_old.append(t["old"])
            t_new.append(t["new"])
        out.append({"model": name, "old_s": statistics.median(t_old), "new_s": statistics.median(t_new),
                    "new/old": statistics.median(ratios), "largest_difference": worst,
                    "keys": len(a), "same_keys": set(a) == set(b)})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.gradients_ab", description=__doc__.splitlines()[0])
    ap.add_argument("--against", required=True, help="the git revision to compare with")
    ap.add_argument("--rounds", type=int, default=15, help="alternating rounds (default: %(default)s)")
    args = ap.parse_args(argv)
    print(f"| model | stride_gradients at {args.against} | this checkout | this / {args.against} | "
          "largest relative difference | same entries |")
    print("| --- | --- | --- | --- | --- | --- |")
    for r in rows(args.against, args.rounds):
        print(f"| {r['model']} | {1e3 * r['old_s']:.2f} ms | {1e3 * r['new_s']:.2f} ms | {r['new/old']:.3f} | "
              f"{r['largest_difference']:.1e} | {'yes' if r['same_keys'] else 'no'} ({r['keys']}) |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
