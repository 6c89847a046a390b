"""The ``pinospine`` command: a thin layer over the Python API.

``pinospine demo`` (the README's main job), ``info``, ``search``, ``sweep``, ``show``,
``export``, ``import``, ``bench``. Bad arguments exit with status 2 and one line on stderr; nothing stored
is touched. This module builds the parser and runs a command; the commands are in ``cli_search``
(search, sweep), ``cli_results`` (show, export, import), ``cli_study``, ``cli_output`` (report,
play, demo) and ``cli_models`` (info, models, bench), their shared checks in ``cli_arguments``.
"""

from __future__ import annotations

import argparse
import sys

from .cli_arguments import DEFAULT_DB
from .cli_models import cmd_bench, cmd_info, cmd_models
from .cli_output import cmd_demo, cmd_play, cmd_report
from .cli_results import cmd_export, cmd_import, cmd_show
from .cli_search import cmd_search, cmd_sweep
from .cli_study import cmd_study
from .errors import PinospineError


def _add_formulation(p: argparse.ArgumentParser) -> None:
    """The modelling-choice flags (docs/formulation.md, "Formulation options")."""
    g = p.add_argument_group("formulation (the modelling choices; defaults: free timing, physical torque "
                             "mapping, joint limits, no force limit)")
    g.add_argument("--timing", choices=["free", "mean_speed"], help="phase timing (default: free)")
    g.add_argument("--torque-mapping", choices=["physical", "dissertation"],
                   help="how hip torques act; 'dissertation' is Appendix B's NON-PHYSICAL mapping (default: physical)")
    g.add_argument("--no-joint-limits", action="store_true", help="no anatomical joint ranges")
    g.add_argument("--force-limit", metavar="N_S", help="enforce |foot impulse| <= N_S N*s (e.g. 50, §3.1.8.1)")
    g.add_argument("--min-stance", metavar="S",
                   help="each stance lasts at least S seconds (e.g. 0.02; default: only the 1 ms floor of every phase)")
    g.add_argument("--cost", choices=["actuator_work", "kinetic_energy", "joint_work", "absolute_power",
                                      "absolute_power_ankle"],
                   help="what the CoT measures: absolute_power_ankle, every actuator's |power| integrated over the "
                        "stride, through every impulse, the ankle impulse an actuator of its own (the foot "
                        "force's positive work charged to them); absolute_power, the same with the ankle's and the "
                        "foot force's works netted as the ground's; "
                        "actuator_work, the same with each joint impulse at its net work (the default until "
                        "2026-12-22); eq. 3.11's kinetic-energy changes (the dissertation's); or the joints' "
                        "work alone (default: absolute_power_ankle)")


def _sub(sub, name: str, text: str) -> argparse.ArgumentParser:
    """A subcommand whose one-line help is also its description."""
    return sub.add_parser(name, help=text, description=text)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pinospine", description="Planar rigid and articulated bounding quadrupeds on "
                                "Pinocchio: gait search, sweeps, results.")
    p.add_argument("--version", action="version", version=_version())
    sub = p.add_subparsers(dest="command", required=True)

    d = _sub(sub, "demo", "quick search at the reference point of each model (the README's main job)")
    d.add_argument("--out-dir", default="pinospine-demo", help="output folder (default: %(default)s)")
    d.add_argument("--out", dest="out_dir", help=argparse.SUPPRESS)  # deprecated alias of --out-dir
    d.add_argument("--db", help="results database (default: OUT/results.sqlite)")
    d.add_argument("--budget", default="quick", help="quick|standard|paper|N evaluations (default: %(default)s)")
    d.add_argument("--rng", type=int, default=0, help="random seed (default: %(default)s)")
    d.add_argument("--refine", action=argparse.BooleanOptionalAction, default=True,
                   help="end each search with the local refinement (the default); --no-refine: annealing alone")
    d.add_argument("--quiet", action="store_true", help="no progress bars")
    d.set_defaults(func=cmd_demo)

    i = _sub(sub, "info", "model parameters and a dynamics sanity table")
    i.add_argument("--model", nargs="+", default=["rigid", "articulated"], help="models or URDF paths")
    i.set_defaults(func=cmd_info)

    s = _sub(sub, "search", "search a gait at one speed and stride frequency")
    from .robots import model_names  # search and sweep --model also take the derived robots' model names

    s.add_argument("--model", default="rigid", choices=["rigid", "articulated", *model_names()],
                   help="the back, or a derived robot's model (docs/robots.md) (default: %(default)s)")
    s.add_argument("--speed", required=True, help="m/s")
    s.add_argument("--stride-frequency", required=True, help="strides per second")
    s.add_argument("--budget", default="quick", help="quick|standard|paper|N evaluations (default: %(default)s)")
    s.add_argument("--rng", type=int, default=0, help="seed of the annealer (default: %(default)s)")
    s.add_argument("--fixed-torques", action="store_true", help="keep the stance torques at their seed values")
    s.add_argument("--constructive", action="store_true", help="also build a seed stance-first (1-3 minutes)")
    s.add_argument("--refine", action=argparse.BooleanOptionalAction, default=True,
                   help="end with the local refinement (SLSQP on the CoT under every constraint; the default); "
                        "--no-refine: annealing alone")
    s.add_argument("--json", help="write the best gait's JSON here")
    _add_formulation(s)
    s.add_argument("--db", help="also store the point in this results database")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=cmd_search)

    w = _sub(sub, "sweep", "speed x stride-frequency sweep into a results database")
    w.add_argument("--model", default="both", choices=["rigid", "articulated", "both", *model_names()],
                   help="which backs, or a derived robot's model (default: %(default)s)")
    w.add_argument("--speeds", help="start:stop:step or a comma list (default: the preset's)")
    w.add_argument("--stride-frequencies", help="start:stop:step or a comma list (default: the preset's)")
    w.add_argument("--preset", default="quick", choices=["quick", "standard", "paper"],
                   help="grid and budget ladder (default: %(default)s; standard and paper: the dissertation's grid)")
    w.add_argument("--budget", help="one search per point at quick|standard|paper|N (default: the preset's ladder)")
    w.add_argument("--budgets", help="escalating per-point budget ladder, e.g. quick,standard,9000")
    w.add_argument("--max-retries", type=int, help="re-searches of an infeasible point once a neighbour is feasible")
    w.add_argument("--yes", action="store_true", help="run a grid of more than 1000 points")
    w.add_argument("--retry-infeasible", action="store_true",
                   help="search the stored infeasible points of the grid again instead of skipping them")
    w.add_argument("--refine", action=argparse.BooleanOptionalAction, default=True,
                   help="end every point's search with the local refinement (budget labels +refine; the default); "
                        "--no-refine: annealing alone")
    w.add_argument("--db", default=DEFAULT_DB, help="results database (default: %(default)s)")
    w.add_argument("--workers", type=int, help="local worker processes (default: every core)")
    w.add_argument("--scheduler", help="tcp://HOST:PORT of a Dask distributed scheduler")
    w.add_argument("--rng", type=int, default=0,
                   help="annealer seed of every point's first search (default: %(default)s)")
    w.add_argument("--constructive", nargs="?", const="yes", default="auto",
                   choices=["yes", "fallback", "never", "auto"],
                   help="build seeds stance-first: yes (every point), fallback (the last rung of a point with no "
                        "feasible neighbour; the standard/paper presets' default), never")
    _add_formulation(w)
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    w.set_defaults(func=cmd_sweep)

    mo = _sub(sub, "models", "planar virtual-leg models derived from the quadrupeds of example-robot-data "
              "(docs/robots.md)")
    mo.add_argument("action", choices=["list", "derive"],
                    help="list: the derivable robots and their parameters; derive: write one robot's URDF")
    mo.add_argument("robot", nargs="?", help="derive: the robot (a name `models list` shows)")
    mo.add_argument("--spine", action="store_true",
                    help="derive: the spine-jointed model (torso split at its midpoint)")
    mo.add_argument("-o", "--out", metavar="NAME.urdf",
                    help="derive: the URDF to write (default: the user cache, ~/.cache/pinospine/robots)")
    mo.set_defaults(func=cmd_models)

    sh = _sub(sub, "show", "the stored points as a table (or JSON)")
    sh.add_argument("--db", default=DEFAULT_DB, help="results database (default: %(default)s)")
    sh.add_argument("--format", choices=["table", "json"], default="table",
                    help="a table with units, or a JSON list with one object per stored row (default: %(default)s)")
    sh.add_argument("--json", action="store_true", help=argparse.SUPPRESS)  # deprecated: --format json
    sh.set_defaults(func=cmd_show)

    e = _sub(sub, "export", "export the stored points")
    e.add_argument("--db", default=DEFAULT_DB, help="results database (default: %(default)s)")
    e.add_argument("--format", choices=["json", "csv", "jsonl.gz"], default="json",
                   help="json / csv (summary rows), or jsonl.gz: every row with its gait, for `pinospine import`")
    e.add_argument("--out", help="file to write (default: stdout)")
    e.set_defaults(func=cmd_export)

    im = _sub(sub, "import", "store the rows of a `pinospine export --format jsonl.gz` file")
    im.add_argument("file", help="the .jsonl.gz export")
    im.add_argument("--db", default=DEFAULT_DB, help="results database (default: %(default)s)")
    im.set_defaults(func=cmd_import)

    st = _sub(sub, "study", "the rigid-versus-spine study under each formulation variant (docs/study.md)")
    st.add_argument("action", choices=["run", "refine", "convergence", "mechanism", "outputs", "report"],
                    help="run: compute (or continue) variants for --minutes and write their docs/study files; "
                         "refine: refine every stored gait locally (SLSQP) and rewrite those files; "
                         "convergence: best CoT against budget and rng at six (or eight) points per model; "
                         "mechanism: the ground ledger of the variants' best and shared-frequency gaits "
                         "(docs/study/mechanism-<variant>.csv); "
                         "outputs: rewrite those files from the databases; report: write docs/study.md")
    st.add_argument("variant", nargs="*", default=["default"], help="variant names (pinospine.study.VARIANTS)")
    st.add_argument("--minutes", type=float, default=60.0, help="no point starts after this (default: %(default)s)")
    st.add_argument("--workers", type=int, help="local worker processes (default: every core)")
    st.add_argument("--preset", choices=["quick", "standard", "paper"],
                    help="budget ladder (default: the variant's own, else standard)")
    st.add_argument("--retry-infeasible", action="store_true",
                    help="run: search the stored infeasible points again (e.g. with --preset paper; a "
                         "variant computed from another's gaits refines them again from the source's)")
    st.add_argument("--neighbours", action="store_true",
                    help="refine: also start from each feasible neighbour's stored gait")
    st.add_argument("--again", action="store_true", help="refine: also the points a pass already refined")
    st.add_argument("--refine", action="store_true",
                    help="convergence: end every search with the local refinement")
    st.add_argument("--budgets", nargs="+", choices=["quick", "standard", "paper"],
                    help="convergence: only these budgets (default: all three)")
    st.add_argument("--paper-points", action="store_true",
                    help="convergence: only the three points per model of study.CONVERGENCE_PAPER_POINTS")
    st.add_argument("--quiet", action="store_true", help="no progress bar")
    st.set_defaults(func=cmd_study)

    rp = _sub(sub, "report", "the analysis report of a results database: PNG figures and one self-contained HTML page "
              "(docs/report.md)")
    rp.add_argument("--db", default=DEFAULT_DB, help="results database to report on (default: %(default)s)")
    rp.add_argument("-o", "--out", required=True, metavar="DIR",
                    help="output folder: index.html, figures/ and playback/ are written there")
    rp.add_argument("--quiet", action="store_true", help="no progress bar")
    rp.set_defaults(func=cmd_report)

    pl = _sub(sub, "play", "play a gait in the browser: a live meshcat viewer on 127.0.0.1, or one static page "
              "(docs/playback.md)")
    pl.add_argument("gait", nargs="?", metavar="GAIT", help="gait JSON file (or select a stored point with --db)")
    pl.add_argument("--db", help="results database to take the gait from (with --model, --speed, --stride-frequency)")
    pl.add_argument("--model", help="with --db: the model (rigid, articulated or a derived model's name)")
    pl.add_argument("--speed", help="with --db: m/s")
    pl.add_argument("--stride-frequency", help="with --db: strides per second")
    _add_formulation(pl)
    pl.add_argument("--compare", metavar="OTHER",
                    help="play another gait beside it, aligned by stride fraction: a gait JSON file, or with --db a "
                         "model name (its stored point at the same speed, stride frequency and formulation)")
    pl.add_argument("--slow", default="1", help="play this many times slower than real time (default: %(default)s)")
    pl.add_argument("--strides", type=int, default=3, help="strides in sequence before the loop (default: %(default)s)")
    pl.add_argument("--travel", action="store_true",
                    help="the body runs through a wide, still view (default: a treadmill, the camera on the body)")
    pl.add_argument("--fps", help="frames per second (default: 30 live, 60 keyframes in --html)")
    pl.add_argument("--html", metavar="FILE", help="write the self-contained static page here instead (no server)")
    pl.add_argument("--no-browser", action="store_true", help="serve and print the URL only")
    pl.add_argument("--host", help="address to listen on (default: 127.0.0.1, this machine only)")
    pl.add_argument("--port", type=int, help="port (default: the first free one from 7000; 0: any free one)")
    pl.set_defaults(func=cmd_play)

    b = _sub(sub, "bench", "the benchmark suite (from a source checkout)")
    b.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run, not figures to quote)")
    b.add_argument("--json", help="write every row as JSON here")
    b.set_defaults(func=cmd_bench)
    return p


def _version() -> str:
    from . import __version__

    return f"pinospine {__version__}"


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except PinospineError as exc:
        print(f"pinospine: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pinospine: interrupted (finished points are stored)", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
