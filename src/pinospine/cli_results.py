"""The results-store commands of ``pinospine``: ``show``, ``export`` and ``import``."""

from __future__ import annotations

import csv
import io
import json
import sys
from pathlib import Path

from .cli_arguments import _fmt, _open_store, _output_file, _table
from .errors import PinospineError


def cmd_show(args) -> int:
    with _open_store(args.db) as store:
        rows = store.points()
    if args.json:
        print("pinospine: warning: show --json is deprecated; use --format json (--json names a file elsewhere)",
              file=sys.stderr)
    if args.json or args.format == "json":
        import datetime

        for r in rows:
            for k in ("feasible", "complete", "physical"):
                if r.get(k) is not None:
                    r[k] = bool(r[k])
            if r.get("created") is not None:
                r["created"] = datetime.datetime.fromtimestamp(r["created"], datetime.UTC).isoformat()
            for k in ("attempts", "formulation"):
                if isinstance(r.get(k), str):
                    r[k] = json.loads(r[k])
        print(json.dumps(rows, indent=1))
        return 0
    from pinospine.formulation import formulation

    table = [[r["model"], _fmt(r["speed"], "g"), _fmt(r["stride_frequency"], "g"), r["stage"],
              _fmt(r["cost_of_transport"], ".4f"), "yes" if r["feasible"] else "no",
              _fmt(r["violation_measure"], ".3g"), _fmt(r["max_impulse_force"], ".2f"), str(r["evaluations"]),
              _fmt(r["wall_time"], ".1f"), formulation(r["formulation"]).label()] for r in rows]
    print(_table(table, ["model", "speed m/s", "SF 1/s", "stage", "CoT", "feasible", "violation",
                         "max |I_F| N*s", "evals", "wall s", "formulation"]) if table else "no stored points")
    return 0


def cmd_export(args) -> int:
    _output_file(args.out, "--out")
    if args.format == "jsonl.gz":
        if not args.out:
            raise PinospineError("--out: a file is needed for --format jsonl.gz")
        with _open_store(args.db) as store:
            Path(args.out).parent.mkdir(parents=True, exist_ok=True)
            n = store.export_rows(args.out)
        print(f"{n} rows -> {args.out}")
        return 0
    with _open_store(args.db) as store:
        rows = store.points(with_gait=args.format == "json")
    bad = 0
    if args.format == "json":
        good = []
        for r in rows:
            try:
                r["gait"] = json.loads(r["gait"])
                r["versions"] = json.loads(r["versions"]) if r.get("versions") else None
            except (TypeError, json.JSONDecodeError) as exc:  # one damaged row: said, the others exported
                bad += 1
                print(f"pinospine: error: {args.db}: row {r.get('id')} ({r.get('model')} {r.get('speed')} m/s "
                      f"{r.get('stride_frequency')}/s {r.get('stage')}) has a damaged gait document ({exc}); "
                      "skipped", file=sys.stderr)
                continue
            good.append(r)
        rows = good
        text = json.dumps(rows, indent=1)
    else:
        buf = io.StringIO()
        if rows:
            w = csv.DictWriter(buf, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        text = buf.getvalue()
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text)
    else:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
    return 1 if bad else 0


def cmd_import(args) -> int:
    from pinospine.store import ResultStore, read_export

    _output_file(args.db, "--db")
    points = read_export(args.file, "file")  # the whole file checked before the database is opened
    with ResultStore(args.db) as store:
        n = store.import_points(points)
    print(f"{n} rows written to {args.db}")
    return 0
