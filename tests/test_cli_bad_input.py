"""Every subcommand of the ``pinospine`` command refuses bad input before any work: a table of
cases per subcommand (wrong types, non-finite and non-positive numbers, unknown choices,
missing or wrong files, foreign and damaged databases, damaged exports and gait documents,
output paths that cannot be written). Each case must exit with status 2, print no traceback
and one error line naming the argument and what was expected, print nothing on stdout, write
nothing (every file and folder of the working folder is compared byte for byte) and take well
under a second. The searches, the study's actions and the benchmark suite are replaced by
tripwires, so a case that got past the checks fails instead of computing.

docs/reliability.md lists the classes; the single cases already in tests/test_cli.py are not
repeated here.
"""

from __future__ import annotations

import gzip
import json
import shutil
import sqlite3
import sys
from pathlib import Path

import pytest

import pinospine as ps
import pinospine.documents
import pinospine.live_playback
import pinospine.playback
import pinospine.search
import pinospine.study
import pinospine.study_report
import pinospine.sweep
from pinospine.cli import main
from pinospine.store import ResultStore

D = "{d}"  # the test's working folder in a case's arguments


def _search(*extra):
    return ["search", "--speed", "7.5", "--stride-frequency", "1.5", "--quiet", *extra]


def _sweep(*extra):
    return ["sweep", "--model", "rigid", "--speeds", "7.5", "--stride-frequencies", "1.5", "--db", f"{D}/new.sqlite",
            "--quiet", *extra]


def _demo(*extra):
    return ["demo", "--out-dir", f"{D}/demo", "--quiet", *extra]


def _play_db(*extra):
    return ["play", "--db", f"{D}/store.sqlite", "--model", "rigid", "--speed", "7.5", "--stride-frequency", "1.5",
            "--no-browser", *extra]


# (arguments, the argument the error line must name, what it must say was expected)
CASES = {
    "pinospine": [
        ([], "command", "required"),
        (["frobnicate"], "frobnicate", "invalid choice"),
    ],
    "search": [
        (_search("--speed", "abc"), "--speed", "must be a number"),
        (_search("--speed", "inf"), "--speed", "positive finite number"),
        (_search("--speed=-inf"), "--speed", "positive finite number"),
        (_search("--speed", "0"), "--speed", "positive finite number"),
        (_search("--stride-frequency", "nan"), "--stride-frequency", "positive finite number"),
        (_search("--stride-frequency", "0"), "--stride-frequency", "positive finite number"),
        (_search("--stride-frequency=-2"), "--stride-frequency", "positive finite number"),
        (_search("--budget", "0"), "--budget", "integer >= 4"),
        (_search("--budget", "3"), "--budget", "integer >= 4"),
        (_search("--budget=-5"), "--budget", "integer >= 4"),
        (_search("--budget", "nan"), "--budget", "quick, standard, paper"),
        (_search("--budget", ""), "--budget", "quick, standard, paper"),
        (_search("--budget", "1e3"), "--budget", "quick, standard, paper"),
        (_search("--rng=-1"), "--rng", "non-negative integer"),
        (_search("--rng", "abc"), "--rng", "invalid int value"),
        (_search("--rng", "1.5"), "--rng", "invalid int value"),
        (_search("--force-limit", "nan"), "--force-limit", "positive finite number"),
        (_search("--force-limit", "0"), "--force-limit", "positive finite number"),
        (_search("--force-limit", "abc"), "--force-limit", "must be a number"),
        (_search("--min-stance", "0"), "--min-stance", "positive finite number"),
        (_search("--min-stance", "2"), "--min-stance", "duration in s in"),
        (_search("--model", "both"), "--model", "invalid choice"),
        (["search", "--stride-frequency", "1.5"], "--speed", "required"),
        (_search("--bogus"), "--bogus", "unrecognized arguments"),
        (_search("--json", ""), "--json", "expected a file path"),
        (_search("--json", f"{D}/afile.txt/sub/g.json"), "--json", "expected a folder"),
        (_search("--json", f"{D}/new/g.json", "--budget", "0"), "--budget", "integer >= 4"),
        (_search("--json", f"{D}/new/g.json", "--db", f"{D}/foreign.sqlite"), "db", "not a pinospine results store"),
        (_search("--db", f"{D}/adir"), "--db", "expected a file path"),
        (_search("--db", f"{D}/afile.txt/r.sqlite"), "--db", "expected a folder"),
        (_search("--db", f"{D}/foreign.sqlite"), "db", "not a pinospine results store"),
        (_search("--db", f"{D}/junk.sqlite"), "db", "not a readable pinospine results database"),
        (_search("--db", f"{D}/future.sqlite"), "db", "schema version 99, expected 2"),
        (_search("--db", f"{D}/new.sqlite", "--budget", "0"), "--budget", "integer >= 4"),
        (_search("--db", f"{D}/new.sqlite", "--rng=-1"), "--rng", "non-negative integer"),
        (_search("--db", f"{D}/new.sqlite", "--force-limit=-1"), "--force-limit", "positive finite number"),
    ],
    "sweep": [
        (_sweep("--speeds", "nan"), "--speeds", "positive finite numbers"),
        (_sweep("--speeds", "inf,7"), "--speeds", "positive finite numbers"),
        (_sweep("--speeds", "0"), "--speeds", "positive finite numbers"),
        (_sweep("--speeds=-1,7"), "--speeds", "positive finite numbers"),
        (_sweep("--speeds", "6:9:0"), "--speeds", "start:stop:step"),
        (_sweep("--speeds", "6:9"), "--speeds", "start:stop:step"),
        (_sweep("--speeds", "6:9:x"), "--speeds", "start:stop:step"),
        (_sweep("--speeds", ","), "--speeds", "positive finite numbers"),
        (_sweep("--stride-frequencies", "0"), "--stride-frequencies", "positive finite numbers"),
        (_sweep("--stride-frequencies", "nan:3:0.5"), "--stride-frequencies", "start:stop:step"),
        (_sweep("--speeds", "1:1000:0.5", "--stride-frequencies", "1:3:0.5"), "--yes", "more than 1000"),
        (_sweep("--budget", "0"), "--budget", "integer >= 4"),
        (_sweep("--budget", "3"), "--budget", "integer >= 4"),
        (_sweep("--budget", "lots"), "--budget", "quick, standard, paper"),
        (_sweep("--budgets", "quick,0"), "--budgets", "integer >= 4"),
        (_sweep("--budgets", "quick,,standard"), "--budgets", "quick, standard, paper"),
        (_sweep("--budgets", ","), "--budgets", "quick, standard, paper"),
        (_sweep("--budget", "quick", "--budgets", "quick,standard"), "budgets", "not both"),
        (_sweep("--workers", "0"), "--workers", "positive integer"),
        (_sweep("--workers=-2"), "--workers", "positive integer"),
        (_sweep("--workers", "two"), "--workers", "invalid int value"),
        (_sweep("--rng=-1"), "--rng", "non-negative integer"),
        (_sweep("--max-retries=-1"), "--max-retries", "non-negative integer"),
        (_sweep("--preset", "huge"), "--preset", "invalid choice"),
        (_sweep("--model", "hexapod"), "--model", "invalid choice"),
        (_sweep("--constructive", "maybe"), "--constructive", "invalid choice"),
        (_sweep("--force-limit", "inf"), "--force-limit", "positive finite number"),
        (_sweep("--min-stance", "x"), "--min-stance", "must be a number"),
        (_sweep("--timing", "slow"), "--timing", "invalid choice"),
        (_sweep("--scheduler", "notaurl"), "--scheduler", "tcp://HOST:PORT"),
        (_sweep("--scheduler", "tcp://somehost"), "--scheduler", "tcp://HOST:PORT"),
        (_sweep("--db", f"{D}/adir"), "--db", "expected a file path"),
        (_sweep("--db", f"{D}/afile.txt/r.sqlite"), "--db", "expected a folder"),
        (_sweep("--db", f"{D}/foreign.sqlite"), "db", "not a pinospine results store"),
        (_sweep("--db", f"{D}/junk.sqlite"), "db", "not a readable pinospine results database"),
        (_sweep("--db", f"{D}/future.sqlite"), "db", "schema version 99, expected 2"),
        (_sweep("--db", f"{D}/new/sub/r.sqlite", "--workers", "0"), "--workers", "positive integer"),
        (_sweep("--bogus"), "--bogus", "unrecognized arguments"),
    ],
    "show": [
        (["show", "--db", f"{D}/adir"], "db", "not a results database file"),
        (["show", "--db", f"{D}/foreign.sqlite"], "db", "not a pinospine results database"),
        (["show", "--db", f"{D}/empty.sqlite"], "db", "not a pinospine results database"),
        (["show", "--db", f"{D}/afile.txt"], "db", "not a readable pinospine results database"),
        (["show", "--db", f"{D}/future.sqlite"], "db", "schema version 99, expected 2"),
        (["show", "--db", f"{D}/missing/r.sqlite"], "db", "no results database"),
        (["show", "--format", "json", "--db", f"{D}/foreign.sqlite"], "db", "not a pinospine results database"),
        (["show", "--format", "xml"], "--format", "invalid choice"),
        (["show", "--bogus"], "--bogus", "unrecognized arguments"),
    ],
    "export": [
        (["export", "--db", f"{D}/store.sqlite", "--out", f"{D}/adir"], "--out", "expected a file path"),
        (["export", "--db", f"{D}/store.sqlite", "--out", f"{D}/afile.txt/o.json"], "--out", "expected a folder"),
        (["export", "--db", f"{D}/store.sqlite", "--format", "jsonl.gz"], "--out", "a file is needed"),
        (["export", "--format", "xml"], "--format", "invalid choice"),
        (["export", "--db", f"{D}/missing.sqlite", "--out", f"{D}/new/o.json"], "db", "no results database"),
        (["export", "--db", f"{D}/adir", "--out", f"{D}/o.csv", "--format", "csv"], "db", "a directory"),
        (["export", "--db", f"{D}/foreign.sqlite", "--out", f"{D}/o.json"], "db", "not a pinospine results database"),
        (["export", "--db", f"{D}/junk.sqlite", "--format", "jsonl.gz", "--out", f"{D}/o.jsonl.gz"], "db",
         "not a readable pinospine results database"),
        (["export", "--db", f"{D}/future.sqlite", "--format", "csv"], "db", "schema version 99, expected 2"),
        (["export", "--db", f"{D}/empty.sqlite", "--format", "csv", "--out", f"{D}/o.csv"], "db",
         "not a pinospine results database"),
        (["export", "--bogus"], "--bogus", "unrecognized arguments"),
    ],
    "import": [
        (["import", f"{D}/missing.jsonl.gz", "--db", f"{D}/new.sqlite"], "file", "no export file"),
        (["import", f"{D}/adir", "--db", f"{D}/new.sqlite"], "file", "expected a .jsonl.gz file"),
        (["import", f"{D}/notgz.jsonl.gz", "--db", f"{D}/new.sqlite"], "file", "not a pinospine export"),
        (["import", f"{D}/notgz.jsonl.gz"], "file", "not a pinospine export"),  # the default database
        (["import", f"{D}/truncated.jsonl.gz", "--db", f"{D}/new.sqlite"], "file", "not a pinospine export"),
        (["import", f"{D}/badline.jsonl.gz", "--db", f"{D}/new.sqlite"], "file", "line 1"),
        (["import", f"{D}/list.jsonl.gz", "--db", f"{D}/new.sqlite"], "file", "expected a JSON object"),
        (["import", f"{D}/nocolumns.jsonl.gz", "--db", f"{D}/new.sqlite"], "file", "missing feasible, complete, gait"),
        (["import", f"{D}/badstage.jsonl.gz", "--db", f"{D}/new.sqlite"], "file", "stage must be one of"),
        (["import", f"{D}/nanspeed.jsonl.gz", "--db", f"{D}/new.sqlite"], "file", "speed must be a finite positive"),
        (["import", f"{D}/badformulation.jsonl.gz", "--db", f"{D}/new.sqlite"], "file", "not a formulation"),
        (["import", f"{D}/gaitnotjson.jsonl.gz", "--db", f"{D}/new.sqlite"], "file", "gait: not a JSON gait document"),
        (["import", f"{D}/gaitinvalid.jsonl.gz", "--db", f"{D}/new.sqlite"], "file",
         "gait document: phases[1].q0: expected 7 finite numbers"),
        (["import", f"{D}/secondbad.jsonl.gz", "--db", f"{D}/store.sqlite"], "file", "line 2"),
        (["import", f"{D}/good.jsonl.gz", "--db", f"{D}/adir"], "--db", "expected a file path"),
        (["import", f"{D}/good.jsonl.gz", "--db", f"{D}/afile.txt/r.sqlite"], "--db", "expected a folder"),
        (["import", f"{D}/good.jsonl.gz", "--db", f"{D}/foreign.sqlite"], "db", "not a pinospine results store"),
        (["import", f"{D}/good.jsonl.gz", "--db", f"{D}/junk.sqlite"], "db", "not a readable pinospine results"),
        (["import", f"{D}/good.jsonl.gz", "--db", f"{D}/future.sqlite"], "db", "schema version 99, expected 2"),
        (["import", "--db", f"{D}/new.sqlite"], "file", "required"),
        (["import", f"{D}/good.jsonl.gz", "--bogus"], "--bogus", "unrecognized arguments"),
    ],
    "info": [
        (["info", "--model", "hexapod"], "model", "'rigid', 'articulated' or the path of a URDF file"),
        (["info", "--model", "rigid", "hexapod"], "model", "'rigid', 'articulated' or the path of a URDF file"),
        (["info", "--model", f"{D}/missing.urdf"], "model", "does not exist"),
        (["info", "--model", f"{D}/adir"], "model", "is a directory, not a URDF file"),
        (["info", "--model", f"{D}/bad.urdf"], "model", "malformed URDF"),
        (["info", "--model", f"{D}/gait.json"], "model", "malformed URDF"),
        (["info", "--model"], "--model", "expected at least one argument"),
        (["info", "--bogus"], "--bogus", "unrecognized arguments"),
    ],
    "demo": [
        (_demo("--budget", "0"), "--budget", "integer >= 4"),
        (_demo("--budget", "3"), "--budget", "integer >= 4"),
        (_demo("--budget", "nan"), "--budget", "quick, standard, paper"),
        (_demo("--rng=-1"), "--rng", "non-negative integer"),
        (_demo("--rng", "x"), "--rng", "invalid int value"),
        (["demo", "--out-dir", f"{D}/afile.txt", "--quiet"], "--out-dir", "expected a folder"),
        (["demo", "--out-dir", f"{D}/afile.txt/sub", "--quiet"], "--out-dir", "expected a folder"),
        (_demo("--db", f"{D}/adir"), "--db", "expected a file path"),
        (_demo("--db", f"{D}/afile.txt/r.sqlite"), "--db", "expected a folder"),
        (_demo("--db", f"{D}/foreign.sqlite"), "db", "not a pinospine results store"),
        (_demo("--db", f"{D}/future.sqlite"), "db", "schema version 99, expected 2"),
        (_demo("--bogus"), "--bogus", "unrecognized arguments"),
    ],
    "study": [
        (["study", "run", "nosuch"], "variant", "default, joint_work, kinetic_energy, legacy"),
        (["study", "run", "default", "nosuch"], "variant", "default, joint_work, kinetic_energy, legacy"),
        (["study", "refine", "nosuch"], "variant", "default, joint_work, kinetic_energy, legacy"),
        (["study", "convergence", "nosuch"], "variant", "default, joint_work, kinetic_energy, legacy"),
        (["study", "outputs", "nosuch"], "variant", "default, joint_work, kinetic_energy, legacy"),
        (["study", "report", "nosuch"], "variant", "default, joint_work, kinetic_energy, legacy"),
        (["study", "outputs", "default"], "variant 'default'", "no results database"),
        (["study", "bogus"], "action", "invalid choice"),
        (["study", "run", "--preset", "huge"], "--preset", "invalid choice"),
        (["study", "run", "--minutes", "nan"], "--minutes", "positive finite number"),
        (["study", "run", "--minutes", "inf"], "--minutes", "positive finite number"),
        (["study", "run", "--minutes", "0"], "--minutes", "positive finite number"),
        (["study", "run", "--minutes=-1"], "--minutes", "positive finite number"),
        (["study", "run", "--minutes", "abc"], "--minutes", "invalid float value"),
        (["study", "convergence", "--minutes", "nan"], "--minutes", "positive finite number"),
        (["study", "refine", "--minutes", "0"], "--minutes", "positive finite number"),
        (["study", "run", "--workers", "0"], "--workers", "positive integer"),
        (["study", "refine", "--workers", "0"], "--workers", "positive integer"),
        (["study", "convergence", "--workers", "0"], "--workers", "positive integer"),
        (["study", "convergence", "--workers=-1"], "--workers", "positive integer"),
        (["study", "run", "--neighbours"], "--neighbours", "option of `study refine`"),
        (["study", "convergence", "--again"], "--again", "option of `study refine`"),
        (["study", "run", "--refine"], "--refine", "option of `study convergence`"),
        (["study", "refine", "--retry-infeasible"], "--retry-infeasible", "option of `study run`"),
        (["study", "run", "--budgets", "paper"], "--budgets", "option of `study convergence`"),
        (["study", "refine", "--paper-points"], "--paper-points", "option of `study convergence`"),
        (["study", "convergence", "--budgets", "huge"], "--budgets", "invalid choice"),
        (["study", "run", "--bogus"], "--bogus", "unrecognized arguments"),
    ],
    "bench": [
        (["bench", "--json", f"{D}/adir"], "--json", "expected a file path"),
        (["bench", "--json", f"{D}/afile.txt/b.json"], "--json", "expected a folder"),
        (["bench", "--json", ""], "--json", "expected a file path"),
        (["bench", "--quick"], "bench", "from the root of a checkout"),  # run outside a checkout
        (["bench", "quick"], "quick", "unrecognized arguments"),
        (["bench", "--bogus"], "--bogus", "unrecognized arguments"),
    ],
    "models": [
        (["models"], "action", "required"),
        (["models", "lists"], "action", "invalid choice"),
        (["models", "derive"], "robot", "needs a robot"),
        (["models", "derive", "spot"], "robot", "solo12"),
        (["models", "derive", "solo12_spine"], "robot", "solo12"),  # a model's name, not a robot's
        (["models", "derive", "solo12", "-o", f"{D}/adir"], "--out", "expected a file path"),
        (["models", "derive", "solo12", "-o", f"{D}/afile.txt/sub/s.urdf"], "--out", "expected a folder"),
        (["models", "derive", "solo12", "-o", f"{D}/solo12.xml"], "--out", "a .urdf file"),
        (["models", "derive", "solo12", "-o", ""], "--out", "expected a file path"),
        (["models", "derive", "spot", "-o", f"{D}/spot.urdf"], "robot", "must be one of"),
        (["models", "list", "solo12"], "robot", "takes no robot"),
        (["models", "list", "--spine"], "--spine", "option of `models derive`"),
        (["models", "list", "-o", f"{D}/x.urdf"], "--out", "option of `models derive`"),
        (["models", "derive", "solo12", "--bogus"], "--bogus", "unrecognized arguments"),
        (["sweep", "--model", "solo13", "--db", f"{D}/new.sqlite"], "--model", "invalid choice"),
        (["search", "--model", "spot", "--speed", "5", "--stride-frequency", "2"], "--model", "invalid choice"),
    ],
    "report": [
        (["report", "--db", f"{D}/adir", "-o", f"{D}/rep"], "db", "not a results database file"),
        (["report", "--db", f"{D}/foreign.sqlite", "-o", f"{D}/rep"], "db", "not a pinospine results database"),
        (["report", "--db", f"{D}/afile.txt", "-o", f"{D}/rep"], "db", "not a readable pinospine results database"),
        (["report", "--db", f"{D}/future.sqlite", "-o", f"{D}/rep"], "db", "schema version 99, expected 2"),
        (["report", "--db", f"{D}/missing/r.sqlite", "-o", f"{D}/rep"], "db", "no results database"),
        (["report", "--db", f"{D}/store.sqlite", "-o", f"{D}/afile.txt"], "--out", "expected a folder"),
        (["report", "--db", f"{D}/store.sqlite", "-o", f"{D}/afile.txt/sub"], "--out", "is a file, not a folder"),
        (["report", "--db", f"{D}/store.sqlite", "-o", ""], "--out", "expected a folder"),
        (["report", "--db", f"{D}/store.sqlite"], "--out", "required"),
        (["report", "-o", f"{D}/rep", "--bogus"], "--bogus", "unrecognized arguments"),
    ],
    "play": [
        (["play"], "gait", "expected a gait JSON file"),
        (["play", f"{D}/missing.json"], "gait", "no gait file"),
        (["play", f"{D}/adir"], "gait", "expected a gait JSON file"),
        (["play", f"{D}/gait.json"], "gait", "not a JSON gait document"),
        (["play", f"{D}/bad.urdf"], "gait", "not a JSON gait document"),
        (["play", f"{D}/good_gait.json", "--compare", f"{D}/missing.json"], "--compare", "no gait file"),
        (["play", f"{D}/good_gait.json", "--compare", f"{D}/gait.json"], "--compare", "not a JSON gait document"),
        (["play", f"{D}/good_gait.json", "--compare", "rigid"], "--compare", "no gait file"),  # a model: only with --db
        (["play", f"{D}/good_gait.json", "--slow", "0"], "--slow", "positive finite number"),
        (["play", f"{D}/good_gait.json", "--slow", "nan"], "--slow", "positive finite number"),
        (["play", f"{D}/good_gait.json", "--slow", "abc"], "--slow", "must be a number"),
        (["play", f"{D}/good_gait.json", "--fps", "0"], "--fps", "positive finite number"),
        (["play", f"{D}/good_gait.json", "--strides", "0"], "--strides", "positive integer"),
        (["play", f"{D}/good_gait.json", "--strides", "two"], "--strides", "invalid int value"),
        (["play", f"{D}/good_gait.json", "--port", "70000"], "--port", "0 to 65535"),
        (["play", f"{D}/good_gait.json", "--port=-1"], "--port", "0 to 65535"),
        (["play", f"{D}/good_gait.json", "--host", ""], "--host", "an address to listen on"),
        (["play", f"{D}/good_gait.json", "--html", f"{D}/adir"], "--html", "expected a file path"),
        (["play", f"{D}/good_gait.json", "--html", f"{D}/afile.txt/p.html"], "--html", "expected a folder"),
        (["play", f"{D}/good_gait.json", "--speed", "7.5"], "--speed", "only with --db"),
        (["play", f"{D}/good_gait.json", "--timing", "free"], "--timing", "only with --db"),
        (["play", f"{D}/good_gait.json", "--db", f"{D}/store.sqlite"], "gait", "not both"),
        (["play", "--db", f"{D}/store.sqlite", "--model", "rigid", "--speed", "7.5"], "--stride-frequency",
         "required with --db"),
        (["play", "--db", f"{D}/store.sqlite", "--speed", "7.5", "--stride-frequency", "1.5"], "--model",
         "required with --db"),
        (_play_db("--speed", "0"), "--speed", "positive finite number"),
        (_play_db("--stride-frequency", "x"), "--stride-frequency", "must be a number"),
        (_play_db("--force-limit", "0"), "--force-limit", "positive finite number"),
        (_play_db(), "db", "no stored rigid gait at 7.5 m/s, 1.5 strides/s"),
        (_play_db("--compare", "articulated"), "db", "no stored rigid gait"),
        (_play_db("--db", f"{D}/missing.sqlite"), "db", "no results database"),
        (_play_db("--db", f"{D}/foreign.sqlite"), "db", "not a pinospine results database"),
        (_play_db("--db", f"{D}/junk.sqlite"), "db", "not a readable pinospine results database"),
        (_play_db("--db", f"{D}/future.sqlite"), "db", "schema version 99, expected 2"),
        (["play", f"{D}/good_gait.json", f"{D}/gait.json"], "gait.json", "unrecognized arguments"),
        (["play", "--bogus"], "--bogus", "unrecognized arguments"),
    ],
}
TABLE = [pytest.param(sub, args, name, expected, id=f"{sub}-{i}")
         for sub, rows in CASES.items() for i, (args, name, expected) in enumerate(rows)]


# ----------------------------------------------------------------------------- the working folder
@pytest.fixture(scope="module")
def gait_doc():
    m = ps.load_model("rigid")
    g = ps.evaluate_gait(m, 7.5, 1.5, ps.default_seed(m, 7.5, 1.5), table=False, samples_per_step=1)
    return json.loads(g.to_json())


def _row(doc, **change):
    row = {"model": "rigid", "speed": 7.5, "stride_frequency": 1.5, "stage": "optimisation", "feasible": False,
           "complete": True, "gait": json.dumps(doc)}
    row.update(change)
    return {k: v for k, v in row.items() if v is not ...}


def _export(path: Path, *lines) -> None:
    with gzip.open(path, "wt", encoding="utf-8") as f:
        for line in lines:
            f.write((line if isinstance(line, str) else json.dumps(line)) + "\n")


def _store(path: Path, schema: str | None = None) -> None:
    """A pinospine store without rows, in rollback-journal mode (reading it creates no -wal/-shm)."""
    ResultStore(path).close()
    conn = sqlite3.connect(path)
    conn.execute("PRAGMA journal_mode=DELETE")
    if schema is not None:
        conn.execute("UPDATE meta SET value=? WHERE key='schema_version'", (schema,))
    conn.commit()
    conn.close()


def _work_started(what):
    def tripwire(*args, **kwargs):
        raise AssertionError(f"work started ({what}) although the input is bad")
    return tripwire


@pytest.fixture(scope="module")
def template(tmp_path_factory, gait_doc):
    """The files the cases point at, made once (each test gets a copy)."""
    d = tmp_path_factory.mktemp("template")
    (d / "adir").mkdir()
    (d / "afile.txt").write_text("not a folder\n")
    conn = sqlite3.connect(d / "foreign.sqlite")
    conn.execute("CREATE TABLE t (a)")
    conn.execute("INSERT INTO t VALUES (1)")
    conn.commit()
    conn.close()
    (d / "junk.sqlite").write_bytes(b"garbage" * 50)
    (d / "empty.sqlite").write_bytes(b"")
    _store(d / "store.sqlite")
    _store(d / "future.sqlite", schema="99")
    (d / "notgz.jsonl.gz").write_text("hello\n")
    good = _row(gait_doc)
    _export(d / "good.jsonl.gz", _row(gait_doc, stage="selection"), good)
    (d / "truncated.jsonl.gz").write_bytes((d / "good.jsonl.gz").read_bytes()[:200])
    _export(d / "badline.jsonl.gz", "{not json")
    _export(d / "list.jsonl.gz", [1, 2])
    _export(d / "nocolumns.jsonl.gz", _row(gait_doc, feasible=..., complete=..., gait=...))
    _export(d / "badstage.jsonl.gz", _row(gait_doc, stage="final"))
    _export(d / "nanspeed.jsonl.gz", _row(gait_doc, speed=float("nan")))  # written as NaN, read back as nan
    _export(d / "badformulation.jsonl.gz", _row(gait_doc, formulation="{bad"))
    _export(d / "gaitnotjson.jsonl.gz", _row(gait_doc, gait="{broken"))
    short = json.loads(json.dumps(gait_doc))
    short["phases"][1]["q0"] = short["phases"][1]["q0"][:6]
    _export(d / "gaitinvalid.jsonl.gz", _row(short))
    _export(d / "secondbad.jsonl.gz", good, _row(gait_doc, model="rigid", speed=8.0, gait="{broken"))
    (d / "bad.urdf").write_text("<robot><link")
    (d / "gait.json").write_text('{"schema": "pinospine.gait/1", "phases": [')
    (d / "good_gait.json").write_text(json.dumps(gait_doc))  # a good gait, for the bad options of `play`
    return d


@pytest.fixture
def workdir(template, tmp_path, monkeypatch):
    d = tmp_path / "work"
    shutil.copytree(template, d)
    monkeypatch.chdir(d)  # the default --db and the study's files land here
    monkeypatch.setattr(ps, "search_gait", _work_started("search_gait"))
    monkeypatch.setattr(pinospine.search, "search_gait", _work_started("search_gait"))
    for name in ("run_variant", "refine_variant", "convergence", "write_outputs"):
        monkeypatch.setattr(pinospine.study, name, _work_started(f"study.{name}"))
    monkeypatch.setattr(pinospine.study_report, "write_report", _work_started("write_report"))
    monkeypatch.setitem(sys.modules, "benchmarks", None)  # never the benchmark suite: "not a checkout"
    monkeypatch.setitem(sys.modules, "benchmarks.__main__", None)
    for name in ("playable", "gait_page"):  # never a playback: a re-evaluation, a page or a server
        monkeypatch.setattr(pinospine.playback, name, _work_started(f"playback.{name}"))
    monkeypatch.setattr(pinospine.live_playback, "LivePlayback", _work_started("LivePlayback"))
    return d


def _snapshot(d: Path) -> dict:
    return {str(p.relative_to(d)): None if p.is_dir() else p.read_bytes() for p in sorted(d.rglob("*"))}


# ----------------------------------------------------------------------------- the table
@pytest.mark.parametrize(("sub", "args", "name", "expected"), TABLE)
def test_bad_input_is_refused_before_any_work(sub, args, name, expected, workdir, capsys):
    argv = [a.replace(D, str(workdir)) for a in args]
    before = _snapshot(workdir)
    capsys.readouterr()
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's refusals
        code = exc.code
    except Exception as exc:  # noqa: BLE001 - on the command line this is a traceback
        pytest.fail(f"{argv}: uncaught {type(exc).__name__}: {exc} (a traceback on the command line)")
    out, err = capsys.readouterr()
    assert code == 2, f"{argv}: exit status {code}"
    assert "Traceback" not in err
    errors = [line for line in err.splitlines() if "error:" in line]
    assert len(errors) == 1, err
    assert all(line.startswith(("usage:", " ")) or line in errors for line in err.splitlines() if line), err
    line = errors[0].replace(str(workdir), D)
    assert line.startswith("pinospine"), line
    assert name in line, f"the error line does not name {name!r}: {line}"
    assert expected in line, f"the error line does not say {expected!r}: {line}"
    assert out == "", f"output before the refusal: {out!r}"
    assert _snapshot(workdir) == before, "a file or folder was written or changed"
    # (no timing assertion: the tripwires on the searches, study actions and benchmarks prove
    # that nothing computed; timings belong in benchmarks)


def test_every_subcommand_has_a_table():
    from pinospine.cli import build_parser

    parser = build_parser()
    subs = next(a for a in parser._actions if a.dest == "command").choices
    assert set(subs) <= set(CASES)
    for sub in subs:
        assert len(CASES[sub]) >= 5, sub


def test_a_good_export_still_imports(workdir, capsys):
    """The fixtures' good export is good: the import cases fail for the fault they hold."""
    assert main(["import", str(workdir / "good.jsonl.gz"), "--db", str(workdir / "store.sqlite")]) == 0
    assert "2 rows written" in capsys.readouterr().out
    assert main(["show", "--db", str(workdir / "store.sqlite"), "--format", "json"]) == 0
    assert {r["stage"] for r in json.loads(capsys.readouterr().out)} == {"selection", "optimisation"}
