"""The ``api`` rows A/B: this checkout's model API against another revision's, in one process.

``python -m benchmarks.api_ab --against REV [--rounds N]`` loads ``src/pinospine/models.py`` of
git revision ``REV`` as a second module (``pinospine._models_ab``, on this checkout's other
modules), builds both models, and for every row of :mod:`benchmarks.api` times the API call of
each revision, the ``raw`` Pinocchio calls and the ``mapped`` baseline alternately, ``N`` rounds
(a few ms a sample); each ratio is the median over rounds of the ratios within a round, so the
load of a shared machine cancels out as far as it can.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from . import api, problems
from .common import REPO, measure


def _load_models_at(rev: str):
    src = subprocess.run(["git", "show", f"{rev}:src/pinospine/models.py"], cwd=REPO, check=True,
                         capture_output=True, text=True).stdout
    path = Path(tempfile.mkdtemp(prefix="pinospine-ab-")) / "models.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("pinospine._models_ab", path)
    module = importlib.util.module_from_spec(spec)
    module.__package__ = "pinospine"
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.api_ab", description=__doc__.splitlines()[0])
    ap.add_argument("--against", required=True, metavar="REV", help="git revision whose models.py is the 'before'")
    ap.add_argument("--rounds", type=int, default=15, help="alternating rounds per row (default 15)")
    args = ap.parse_args(argv)
    other = _load_models_at(args.against)
    med = statistics.median
    print(f"{'model':11s} {'call':33s} {'before/raw':>10s} {'after/raw':>9s} {'before/map':>10s} {'after/map':>9s}"
          f" {'raw':>8s} {'mapped':>8s} {'after':>8s}")
    for name in ("rigid", "articulated"):
        ref = problems.reference(name)
        ref_other = dataclasses.replace(ref, model=other.load_model(name))
        for case, case_other in zip(api.cases(ref), api.cases(ref_other), strict=True):
            label, variant, after, raw, _core, _desc, mapped = case
            before = case_other[2]
            t = {k: [] for k in ("after", "raw", "before", "mapped")}
            for _ in range(args.rounds):
                for key, fn in (("after", after), ("raw", raw), ("before", before), ("mapped", mapped)):
                    t[key].append(measure(fn, 3, 0.004).median)

            def ratio(a, b, t=t):
                return med([x / y for x, y in zip(t[a], t[b], strict=True)])

            print(f"{name:11s} {label + (f'[{variant}]' if variant else ''):33s} {ratio('before', 'raw'):9.2f}x"
                  f" {ratio('after', 'raw'):8.2f}x {ratio('before', 'mapped'):9.2f}x {ratio('after', 'mapped'):8.2f}x"
                  f" {med(t['raw']) * 1e6:6.2f}us {med(t['mapped']) * 1e6:6.2f}us {med(t['after']) * 1e6:6.2f}us",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
