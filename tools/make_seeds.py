"""Add shipped seeds for a formulation to ``src/pinospine/data/seeds.json``
(``python tools/make_seeds.py [--formulation JSON] [--speed 7.5]``).

Each seed is the best gait of ``search_gait(model, v, SF, budget="standard", rng=0,
constructive=True, formulation=..., refine=False)`` at the model's reference point (the constructive seed
builds the stances first and keeps the knee directions when the formulation has joint ranges),
in the formulation's decision layout with the torques, recorded with its formulation. Seeds
are inputs to the search, not results: ``tests/test_seeds.py`` re-evaluates every entry from
scratch.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pinospine as ps
from pinospine.decision import decision_names
from pinospine.formulation import formulation
from pinospine.sweep import REFERENCE

PATH = Path(__file__).resolve().parents[1] / "src" / "pinospine" / "data" / "seeds.json"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--formulation", default=None, help="formulation as JSON (default: the default formulation)")
    ap.add_argument("--rng", type=int, default=0)
    args = ap.parse_args(argv)
    form = formulation(args.formulation)
    doc = json.loads(PATH.read_text())
    for kind in ("rigid", "articulated"):
        speed, sf = REFERENCE[kind]
        m = ps.load_model(kind)
        r = ps.search_gait(m, speed, sf, budget="standard", rng=args.rng, constructive=True, progress=False,
                           formulation=form, refine=False)
        g = ps.evaluate_gait(m, speed, sf, r.x, table=False, samples_per_step=4, formulation=form)
        print(kind, "feasible", g.feasible, "CoT", g.cost_of_transport, file=sys.stderr)
        doc["seeds"].append({
            "model": kind, "speed": speed, "stride_frequency": sf,
            "decision_names": list(decision_names(m, with_torques=True, timing=form.timing)),
            "decision": [float(v) for v in r.x], "found_feasible": bool(g.feasible),
            "cost_of_transport_when_found": g.cost_of_transport, "formulation": form.to_dict(),
            "note": f"best of pinospine.search_gait({kind!r}, {speed}, {sf}, budget='standard', rng={args.rng}, "
                    "constructive=True, formulation=..., refine=False); tools/make_seeds.py",
        })
    PATH.write_text(json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
