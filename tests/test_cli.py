"""The pinospine command: help everywhere, a small search end to end, clean errors."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from pinospine.cli import main

SUBCOMMANDS = ["demo", "info", "search", "sweep", "show", "export", "import", "study", "bench", "report",
               "models", "play"]


def run(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "pinospine.cli", *args], capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, "PYTHONWARNINGS": "ignore"})


@pytest.mark.parametrize("sub", [None, *SUBCOMMANDS])
def test_help(sub, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"] if sub is None else [sub, "--help"])
    assert exc.value.code == 0
    assert "usage" in capsys.readouterr().out


def test_info(capsys):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    assert "-9.8100" in out and "rear_torso" in out


def test_search_store_show_export(tmp_path):
    db, js = tmp_path / "r.sqlite", tmp_path / "g.json"
    res = run("search", "--model", "rigid", "--speed", "7.5", "--stride-frequency", "1.5", "--budget", "6",
              "--no-refine", "--json", str(js), "--db", str(db), "--quiet")
    assert res.returncode == 0, res.stderr
    assert "CoT" in res.stdout and "feasible" in res.stdout
    assert json.loads(js.read_text())["schema"] == "pinospine.gait/1"
    res = run("show", "--db", str(db), "--format", "json")
    rows = json.loads(res.stdout)
    assert {r["stage"] for r in rows} == {"selection", "optimisation"}
    for r in rows:
        assert {"model", "speed", "stride_frequency", "stage", "cost_of_transport", "feasible"} <= set(r)
    assert "optimisation" in run("show", "--db", str(db)).stdout
    csv = run("export", "--db", str(db), "--format", "csv").stdout
    assert csv.splitlines()[0].startswith("model,speed,stride_frequency,stage")
    exported = json.loads(run("export", "--db", str(db), "--format", "json").stdout)
    assert exported[0]["gait"]["schema"] == "pinospine.gait/1"


@pytest.mark.parametrize("args", [
    ["search", "--model", "rigid", "--speed", "-1", "--stride-frequency", "1.5"],
    ["search", "--model", "rigid", "--speed", "nan", "--stride-frequency", "1.5"],
    ["search", "--model", "rigid", "--speed", "7.5", "--stride-frequency", "inf"],
    ["search", "--model", "rigid", "--speed", "7.5", "--stride-frequency", "1.5", "--budget", "lots"],
    ["sweep", "--speeds", "9:6:0.5"],
    ["sweep", "--stride-frequencies", "a,b"],
])
def test_bad_arguments_one_clear_line(args, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("pinospine: error:")


def test_unknown_model_and_unreadable_db(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["search", "--model", "hexapod", "--speed", "7", "--stride-frequency", "2"])
    assert exc.value.code == 2
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"garbage" * 50)
    before = junk.read_bytes()
    assert main(["show", "--db", str(junk)]) == 2
    assert "not a" in capsys.readouterr().err
    assert junk.read_bytes() == before  # nothing stored is touched
    assert main(["show", "--db", str(tmp_path / "none.sqlite")]) == 2
    assert not (tmp_path / "none.sqlite").exists()


def test_formulation_flags_reach_the_result(tmp_path, capsys):
    js, db = tmp_path / "g.json", tmp_path / "r.sqlite"
    code = main(["search", "--model", "rigid", "--speed", "7.5", "--stride-frequency", "1.5", "--budget", "4",
                 "--no-refine", "--timing", "mean_speed", "--no-joint-limits", "--torque-mapping", "dissertation",
                 "--force-limit", "50", "--cost", "kinetic_energy", "--min-stance", "0.02", "--json", str(js),
                 "--db", str(db), "--quiet"])
    assert code == 0
    doc = json.loads(js.read_text())
    # (eq. 3.11's cost is the one a formulation object without "cost" means)
    assert doc["formulation"] == {"timing": "mean_speed", "torque_mapping": "dissertation", "joint_limits": False,
                                  "force_limit": 50.0, "min_stance": 0.02}
    assert doc["physical"] is False and "NON-PHYSICAL" in capsys.readouterr().out
    assert main(["show", "--db", str(db)]) == 0
    assert "NON-PHYSICAL" in capsys.readouterr().out


@pytest.mark.parametrize(("args", "needle"), [
    (["--timing", "fast"], "--timing"),
    (["--force-limit", "-3"], "--force-limit"),
    (["--torque-mapping", "cheetah"], "--torque-mapping"),
])
def test_bad_formulation_flags_are_refused(args, needle, capsys):
    with pytest.raises(SystemExit) as exc:
        code = main(["search", "--model", "rigid", "--speed", "7.5", "--stride-frequency", "1.5", *args])
        raise SystemExit(code)
    assert exc.value.code == 2
    assert needle in capsys.readouterr().err


def test_output_paths_are_checked_before_any_work(tmp_path, capsys):
    d = tmp_path / "adir"
    d.mkdir()
    t0 = __import__("time").perf_counter()
    code = main(["search", "--model", "rigid", "--speed", "7.5", "--stride-frequency", "1.5", "--budget", "3000",
                 "--no-refine", "--json", str(d), "--quiet"])
    assert code == 2 and "--json" in capsys.readouterr().err
    assert __import__("time").perf_counter() - t0 < 5.0  # refused before a 3000-evaluation search
    code = main(["sweep", "--model", "rigid", "--speeds", "7.5", "--stride-frequencies", "1.5", "--budget", "3000",
                 "--no-refine", "--db", str(d), "--quiet"])
    assert code == 2 and "--db" in capsys.readouterr().err


def test_every_option_has_help_and_every_subcommand_a_description():
    import argparse

    from pinospine.cli import build_parser

    missing = []
    for action in build_parser()._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sp in action.choices.items():
                if not sp.description:
                    missing.append(name)
                missing += [f"{name} {a.option_strings or a.dest}" for a in sp._actions
                            if not a.help and a.dest != "help"]
    assert not missing


def test_deprecated_spellings_still_work_and_say_so(tmp_path):
    db = tmp_path / "r.sqlite"
    assert run("search", "--model", "rigid", "--speed", "7.5", "--stride-frequency", "1.5", "--budget", "4",
               "--no-refine", "--db", str(db), "--quiet").returncode == 0
    old = run("show", "--db", str(db), "--json")
    assert old.returncode == 0 and "deprecated" in old.stderr
    assert json.loads(old.stdout) == json.loads(run("show", "--db", str(db), "--format", "json").stdout)


def test_a_damaged_row_is_named_and_the_others_still_export(tmp_path):
    import sqlite3

    db = tmp_path / "r.sqlite"
    assert run("search", "--model", "rigid", "--speed", "7.5", "--stride-frequency", "1.5", "--budget", "4",
               "--no-refine", "--db", str(db), "--quiet").returncode == 0
    with sqlite3.connect(db) as c:
        c.execute("UPDATE points SET gait='{not json' WHERE stage='selection'")
    res = run("export", "--db", str(db), "--format", "json")
    assert res.returncode == 1 and "damaged gait document" in res.stderr and str(db) in res.stderr
    assert [r["stage"] for r in json.loads(res.stdout)] == ["optimisation"]
    with sqlite3.connect(db) as c:  # a column missing: one line naming the database
        c.execute("ALTER TABLE points DROP COLUMN max_impulse_force")
    res = run("show", "--db", str(db))
    assert res.returncode == 2 and "cannot be read" in res.stderr and len(res.stderr.strip().splitlines()) == 1
