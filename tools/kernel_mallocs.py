"""Heap allocations per compiled-kernel call, as a function of n_steps (should not grow with it).

    python tools/kernel_mallocs.py

A diagnostic, not a benchmark row. Compiles tools/malloc_count.c (cc), re-runs itself with it in
LD_PRELOAD and counts the malloc/calloc/realloc calls made by one shoot / trajectory call of the
bare extension ``System`` (:func:`pinospine.kernel.compiled.debug_system`) at n_steps = 10 and
1000, on two small models built here (a 7-DoF floating planar bounder and a 5-joint fixed chain).
Whatever does not depend on n_steps is the per-call cost (input conversion, output arrays, Python
objects); the per-step slope must be 0 for the kernel's own code. libpinocchio itself allocates a
6 x nv temporary per aba / computeABADerivatives call for a JointModelComposite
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

SEG_MASS, SEG_IYY, SEG_LEN, SEG_COM = 2.25, 0.0173, 0.3, 0.15


def _link(name: str, mass: float, com_z: float, iyy: float) -> str:
    return (f'<link name="{name}"><inertial><origin xyz="0 0 {com_z}"/><mass value="{mass}"/>'
            f'<inertia ixx="{iyy}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{iyy}"/>'
            "</inertial></link>")


def _joint(name: str, parent: str, child: str, xyz: str) -> str:
    return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}"/><axis xyz="0 1 0"/>'
            '<limit lower="-10" upper="10" effort="1000" velocity="100"/></joint>')


def floating_bounder():
    """7 DoF: a composite planar root (PX, PZ, RY) under a 15 kg torso with a front and a rear
    leg at x = +-0.3 m of two segments each (the shape of tests/kernel_models.floating_bounder)."""
    import pinocchio as pin

    parts = [_link("torso", 15.0, 0.0, 0.4625)]
    for leg, x in (("front", 0.3), ("rear", -0.3)):
        parts += [_link(f"{leg}_thigh", SEG_MASS, -SEG_COM, SEG_IYY),
                  _link(f"{leg}_shank", SEG_MASS, -SEG_COM, SEG_IYY),
                  _joint(f"{leg}_hip", "torso", f"{leg}_thigh", f"{x} 0 0"),
                  _joint(f"{leg}_knee", f"{leg}_thigh", f"{leg}_shank", f"0 0 {-SEG_LEN}")]
    root = pin.JointModelComposite(3)
    root.addJoint(pin.JointModelPX())
    root.addJoint(pin.JointModelPZ())
    root.addJoint(pin.JointModelRY())
    return pin.buildModelFromXML('<robot name="bounder">' + "".join(parts) + "</robot>", root)


def fixed_chain(n: int = 5):
    """A fixed-base serial chain of ``n`` RY joints (a pinned-foot stance model's shape)."""
    import pinocchio as pin

    parts = [_link("base", 1.0, 0.0, 0.01)]
    for k in range(n):
        parts.append(_link(f"l{k}", SEG_MASS * (1 + 0.3 * k), SEG_COM, SEG_IYY * (1 + 0.5 * k)))
        parts.append(_joint(f"j{k}", "base" if k == 0 else f"l{k - 1}", f"l{k}",
                            "0 0 0" if k == 0 else f"0 0 {SEG_LEN}"))
    return pin.buildModelFromXML('<robot name="chain">' + "".join(parts) + "</robot>")


def child() -> int:
    import numpy as np

    from pinospine.kernel import tableau
    from pinospine.kernel.spec import model_spec

    try:
        from pinospine.kernel.compiled import debug_system
    except ImportError as exc:
        print(f"skip: compiled kernel unavailable ({exc})")
        return 0
    count = ctypes.CDLL(os.environ["PINOSPINE_MALLOC_SHIM"]).pinospine_malloc_count
    count.restype = ctypes.c_long
    method = tableau("rk4")
    for name, model, expand in (
            ("bounder7 (spec expanded)", floating_bounder(), True),
            ("bounder7 (composite kept)", floating_bounder(), False),
            ("chain5", fixed_chain(5), True)):
        system = debug_system(model_spec(model, expand=expand), method)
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
            slope = (res[1000] - res[10]) / (990 * method.stages)
            print(f"{name:26s} {what}: mallocs per call {res[10]} (10 steps), {res[1000]} "
                  f"(1000 steps) -> {slope:.3f} per dynamics evaluation")
    return 0


def main() -> int:
    if os.environ.get("PINOSPINE_MALLOC_SHIM"):
        return child()
    with tempfile.TemporaryDirectory() as tmp:
        shim = Path(tmp) / "malloc_count.so"
        subprocess.run(["cc", "-O2", "-shared", "-fPIC", str(HERE / "malloc_count.c"), "-o", str(shim)], check=True)
        env = dict(os.environ, LD_PRELOAD=str(shim), PINOSPINE_MALLOC_SHIM=str(shim))
        return subprocess.run([sys.executable, __file__], env=env).returncode


if __name__ == "__main__":
    sys.exit(main())
