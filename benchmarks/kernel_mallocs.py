"""Heap allocations per kernel shoot, as a function of n_steps (should not grow with it).

    python benchmarks/kernel_mallocs.py

Compiles benchmarks/cpp/malloc_count.c (cc), re-runs itself with it in LD_PRELOAD and counts the
malloc/calloc/realloc calls made by one shoot / trajectory call at n_steps = 10 and 1000.
Whatever does not depend on n_steps is the per-call cost (input conversion, output arrays,
Python objects); the per-step slope must be 0 for the kernel's own code. libpinocchio itself
allocates a 6 x nv temporary per aba / computeABADerivatives call for a JointModelComposite
(model_spec(..., expand=False)); the default expanded spec has none.
"""

from __future__ import annotations

import ctypes
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))


def child() -> None:
    import kernel_models as models
    import kernel_reference as ref
    import numpy as np

    from pinospine.kernel import _loader as _compiled
    from pinospine.kernel.spec import model_spec

    count = ctypes.CDLL(os.environ["PINOSPINE_MALLOC_SHIM"]).pinospine_malloc_count
    count.restype = ctypes.c_long
    kernel = _compiled.load()
    A, b, c = ref.rk4_tableau()
    for name, model, expand in (
            ("bounder7 (spec expanded)", models.floating_bounder(), True),
            ("bounder7 (composite kept)", models.floating_bounder(), False),
            ("chain5", models.fixed_chain(5), True)):
        system = kernel.System(model_spec(model, expand=expand), A, b, c)
        n = model.nv
        q0, v0, tau = np.zeros(n), np.ones(n), np.zeros(n)
        for what, call in (
            ("shoot sens=1", lambda k: system.shoot(q0, v0, tau, 0.1, k, True)),  # noqa: B023 (used at once)
            ("shoot sens=0", lambda k: system.shoot(q0, v0, tau, 0.1, k, False)),  # noqa: B023
            ("trajectory  ", lambda k: system.trajectory(q0, v0, tau, 0.1, k)),  # noqa: B023
        ):
            res = {}
            for k in (10, 1000):
                call(k)
                c0 = count()
                out = call(k)
                res[k] = count() - c0
                del out
            slope = (res[1000] - res[10]) / (990 * len(b))
            print(f"{name:26s} {what}: mallocs per call {res[10]} (10 steps), {res[1000]} "
                  f"(1000 steps) -> {slope:.3f} per dynamics evaluation")


def main() -> int:
    if os.environ.get("PINOSPINE_MALLOC_SHIM"):
        child()
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        shim = Path(tmp) / "malloc_count.so"
        subprocess.run(["cc", "-O2", "-shared", "-fPIC", str(HERE / "cpp" / "malloc_count.c"),
                        "-o", str(shim)], check=True)
        env = dict(os.environ, LD_PRELOAD=str(shim), PINOSPINE_MALLOC_SHIM=str(shim))
        return subprocess.run([sys.executable, __file__], env=env).returncode


if __name__ == "__main__":
    sys.exit(main())
