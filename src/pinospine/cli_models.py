"""The ``pinospine`` commands about the models and the machine: ``info`` (parameters and a
dynamics sanity table), ``models`` (the derived robots, docs/robots.md) and ``bench``."""

from __future__ import annotations

import sys
from pathlib import Path

from .cli_arguments import _fmt, _output_file, _table
from .errors import PinospineError


def cmd_info(args) -> int:
    import numpy as np

    import pinospine as ps

    for m in [ps.load_model(name) for name in args.model]:  # every model loaded (checked) before any output
        print(f"{m!r}  coordinates {', '.join(m.coordinates)}  joints {', '.join(m.joints)}")
        rows = [[b, _fmt(p["mass"], "g"), _fmt(p["inertia"], "g"), _fmt(p["com_offset"], "g")]
                for b, p in m.parameters().items()]
        print(_table(rows, ["body", "mass kg", "I kg*m^2", "COM offset m"]))
        q = np.zeros(m.n)
        q[1] = 0.6
        qd = np.zeros(m.n)
        qd[0] = 7.5
        qdd = m.flight_acceleration(q, qd)
        com_acc = (m.com(q + 1e-4 * qd + 0.5e-8 * qdd) - 2 * m.com(q) + m.com(q - 1e-4 * qd + 0.5e-8 * qdd)) / 1e-8
        q_st = q.copy()
        q_st[1] -= m.feet(q)["rear"][1]
        _, force = m.stance_acceleration(q_st, np.zeros(m.n), "rear")
        print("dynamics sanity (legs straight down, torso level, x' = 7.5 m/s):")
        print(_table([
            ["flight COM acceleration z (m/s^2)", _fmt(float(com_acc[1]), ".4f"), "-9.81 (free fall)"],
            ["total mass (kg)", _fmt(m.total_mass, ".4f"), "24"],
            ["rear stance at rest: ground force Fz (N)", _fmt(float(force[1]), ".3f"),
             "< 24 g = 235.44 (the free front leg falls)"],
            ["potential energy at z = 0.6 (J)", _fmt(m.potential_energy(q), ".3f"), "M g z_com"],
            ["kinetic energy at 7.5 m/s (J)", _fmt(m.kinetic_energy(q, qd), ".3f"), "0.5 M v^2 = 675"],
        ], ["check", "value", "expected"]))
        print()
    return 0


def cmd_models(args) -> int:
    """``models list`` / ``models derive ROBOT [--spine] [-o NAME.urdf]`` (docs/robots.md)."""
    from pinospine import robots
    from pinospine.sweep import reference

    if args.action == "list":
        if args.robot is not None:
            raise PinospineError(f"robot: `models list` takes no robot (that is `models derive ROBOT`), got "
                                 f"{args.robot!r}")
        for flag, given in (("--spine", args.spine), ("--out", args.out is not None)):
            if given:
                raise PinospineError(f"{flag} is an option of `models derive`, not of `models list`")
        have = robots.available()
        rows = []
        for name, (_, title) in robots.ROBOTS.items():
            if have[name] is None:
                rows.append([name, title, "-", "-", "-", "-", "-", "not shipped by the installed example-robot-data"])
                continue
            d = robots.derivation(name)
            v, sf = reference(name)
            rows.append([name, title, _fmt(d.total_mass, ".2f"), _fmt(d.legs["rear"].upper_length, ".3f"),
                         _fmt(d.legs["rear"].lower_length, ".3f"), _fmt(2 * d.half_length, ".3f"),
                         _fmt(d.froude_scale, ".3f"),
                         f"{v:g} m/s at {sf:g} /s (rigid), {reference(name + robots.SPINE_SUFFIX)[1]:g} /s (spine)"])
        print(_table(rows, ["robot", "", "mass kg", "thigh m", "shank m", "hip-hip m", "Froude scale",
                            "reference point"]))
        print("models: ROBOT (rigid back) and ROBOT_spine (spine joint), e.g. `pinospine sweep --model solo12`; "
              "write one with `pinospine models derive ROBOT [--spine] -o NAME.urdf`")
        return 0
    if args.robot is None:
        raise PinospineError("robot: `models derive` needs a robot (one of `pinospine models list`)")
    if args.robot not in robots.ROBOTS:
        raise PinospineError(f"robot must be one of {', '.join(robots.ROBOTS)}; got {args.robot!r}")
    out = _output_file(args.out, "--out")
    if out is not None and out.suffix.lower() != ".urdf":
        raise PinospineError(f"--out must name a .urdf file (NAME.urdf), got {args.out!r}")
    m, path = robots.derive_model(args.robot, spine=args.spine, path=out)
    v, sf = reference(m.name)
    print(f"wrote {path}: {m!r} from {m.source}")
    rows = [[b, _fmt(p["mass"], ".4g"), _fmt(p["inertia"], ".4g"), _fmt(p["com_offset"], ".4g")]
            for b, p in m.parameters().items()]
    print(_table(rows, ["body", "mass kg", "I kg*m^2", "COM offset m"]))
    print(f"Froude scale {robots.froude_scale(m):.4f}: reference point {v:g} m/s at {sf:g} strides/s; load it with "
          f"ps.load_model({str(path)!r}) or by its name {m.name!r}")
    return 0


def cmd_bench(args) -> int:
    json_path = _output_file(args.json, "--json")  # before the suite runs (minutes), not after
    if (Path.cwd() / "benchmarks" / "__main__.py").is_file() and str(Path.cwd()) not in sys.path:
        sys.path.insert(0, str(Path.cwd()))  # a console script's sys.path does not hold the checkout
    try:
        from benchmarks.__main__ import main as bench_main
    except ImportError as exc:
        raise PinospineError("bench: the benchmark suite lives in the source tree; run `pinospine bench` or "
                             "`python -m benchmarks` from the root of a checkout") from exc
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
    argv = (["--quick"] if args.quick else []) + (["--json", args.json] if args.json else [])
    return int(bench_main(argv) or 0)
