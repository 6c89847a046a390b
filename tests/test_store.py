"""The SQLite results store: atomic points, no duplicates, concurrent writers, clear errors."""

from __future__ import annotations

import json
import multiprocessing as mp
import sqlite3

import pytest

import pinospine as ps
from pinospine.store import ResultStore


def row(model="rigid", speed=7.5, sf=1.5, stage="optimisation", cot=0.3):
    doc = {"schema": "pinospine.gait/1", "decision": [0.0]}
    return {"model": model, "speed": speed, "stride_frequency": sf, "stage": stage, "feasible": False,
            "complete": True, "cost_of_transport": cot, "selection_objective": 1.0, "total_work": 2.0,
            "violation_measure": 0.5, "n_violations": 1, "budget": "quick", "rng": 0, "seed_origin": "builtin",
            "evaluations": 10, "wall_time": 1.0, "gait": json.dumps(doc)}


def test_put_get_and_no_duplicates(tmp_path):
    db = tmp_path / "r.sqlite"
    with ResultStore(db) as s:
        assert s.put_point([row(stage="selection"), row()]) == 2
        assert s.put_point([row(cot=9.9)]) == 0  # the point is already stored: kept, not duplicated
        assert s.has("rigid", 7.5000000001, 1.5)
        assert s.get("rigid", 7.5, 1.5).cost_of_transport == 0.3
        assert s.finished("rigid") == [(7.5, 1.5)]
        assert len(s.points()) == 2
        assert s.get("rigid", 7.5, 1.5).gait_document["schema"] == "pinospine.gait/1"
        versions = json.loads(s.points(with_gait=True)[0]["versions"])
        assert {"pinospine", "pin", "numpy", "scipy", "python"} <= set(versions)


def _writer(path, k):
    with ResultStore(path) as s:
        for i in range(20):
            s.put_point([row(speed=6.0 + 0.1 * i, sf=1.0 + k, stage="selection"),
                         row(speed=6.0 + 0.1 * i, sf=1.0 + k)])
            s.put_point([row(speed=6.0 + 0.1 * i, sf=1.0)])  # both writers race on these


def test_two_writers_do_not_corrupt(tmp_path):
    db = tmp_path / "shared.sqlite"
    ResultStore(db).close()
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_writer, args=(str(db), k)) for k in (1, 2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
        assert p.exitcode == 0
    with ResultStore(db) as s:
        rows = s.points()
    keys = [(r["model"], r["speed"], r["stride_frequency"], r["stage"]) for r in rows]
    assert len(keys) == len(set(keys)) == 20 * 4 + 20
    assert sqlite3.connect(db).execute("PRAGMA integrity_check").fetchone()[0] == "ok"


def test_bad_databases(tmp_path):
    with pytest.raises(ps.PinospineError, match="no results database"):
        ResultStore(tmp_path / "missing.sqlite", readonly=True)
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"this is not sqlite" * 100)
    with pytest.raises(ps.PinospineError, match="not a"):
        ResultStore(junk)
    other = tmp_path / "other.sqlite"
    sqlite3.connect(other).execute("CREATE TABLE t (a)").connection.commit()
    with pytest.raises(ps.PinospineError, match="not a pinospine results database"):
        ResultStore(other, readonly=True)


def test_someone_elses_database_is_never_written_to(tmp_path):
    import sqlite3

    other = tmp_path / "other.sqlite"
    with sqlite3.connect(other) as c:
        c.execute("CREATE TABLE patients (name TEXT)")
    before = other.read_bytes()
    with pytest.raises(ps.PinospineError, match="not a pinospine results store"):
        ResultStore(other)
    with pytest.raises(ps.PinospineError, match="not a pinospine results database"):
        ResultStore(other, readonly=True)
    with sqlite3.connect(other) as c:
        assert [r[0] for r in c.execute("SELECT name FROM sqlite_master WHERE type='table'")] == ["patients"]
    assert other.read_bytes() == before
    with pytest.raises(ps.PinospineError, match="is a directory"):
        ResultStore(tmp_path)


def test_claims_share_points_and_free_those_of_ended_owners(tmp_path):
    import socket

    from pinospine.store import claim_owner

    with ResultStore(tmp_path / "c.sqlite") as s:
        a, b = claim_owner(), claim_owner() + "x"
        assert s.claim("rigid", 7.5, 1.5, None, a)
        assert not s.claim("rigid", 7.5, 1.5, None, b)  # a live claim of another owner
        assert s.claim("rigid", 7.5, 1.8, None, b)
        s.release("rigid", 7.5, 1.5, None, a)
        assert s.claim("rigid", 7.5, 1.5, None, b)  # released
        dead = f"{socket.gethostname()}:999999999:dead"  # a pid that does not run here
        assert s.claim("rigid", 8.0, 1.5, None, dead)
        assert s.claim("rigid", 8.0, 1.5, None, a)  # its owner has ended: free at once
        assert s.claim("rigid", 8.5, 1.5, None, "elsewhere:1:x", lease=-1.0)
        assert s.claim("rigid", 8.5, 1.5, None, a)  # another host's claim whose lease ran out
