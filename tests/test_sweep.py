"""Sweeps: grids, resume after kill -9, and a Dask cluster that loses a worker mid-sweep."""

from __future__ import annotations

import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

import pinospine as ps
from pinospine.sweep import grid, parse_grid

BIN = Path(sys.executable).parent


def test_parse_grid():
    assert parse_grid("6:9:0.5", "speeds") == (6.0, 6.5, 7.0, 7.5, 8.0, 8.5, 9.0)
    assert parse_grid("7.0,7.5", "speeds") == (7.0, 7.5)
    with pytest.raises(ps.PinospineError, match="speeds"):
        parse_grid("-1,2", "speeds")


def test_presets():
    paper = grid(["rigid", "articulated"], preset="paper")
    rigid = [p for p in paper if p.model == "rigid"]
    assert {p.speed for p in rigid} == {6.0, 6.5, 7.0, 7.5, 8.0, 8.5, 9.0}
    assert min(p.stride_frequency for p in rigid) == 0.9 and max(p.stride_frequency for p in rigid) == 3.0
    art = [p for p in paper if p.model == "articulated"]
    assert min(p.stride_frequency for p in art) == 2.2 and max(p.stride_frequency for p in art) == 4.5
    assert (rigid[0].speed, rigid[0].stride_frequency) == (7.5, 1.5)  # nearest-first from the reference


def rows(db):
    try:
        with sqlite3.connect(db) as c:
            return c.execute("SELECT model, speed, stride_frequency, stage FROM points").fetchall()
    except sqlite3.OperationalError:  # the sweep is still creating the file
        return []


def test_resume_after_kill(tmp_path):
    db = tmp_path / "sweep.sqlite"
    args = [str(BIN / "pinospine"), "sweep", "--model", "rigid", "--speeds", "7.5",
            "--stride-frequencies", "1.5,1.8,2.1", "--budget", "6",
            "--no-refine", "--workers", "1", "--db", str(db), "--quiet"]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 240
    while time.time() < deadline:
        if db.exists() and len(rows(db)) >= 2:  # the first point is committed
            break
        time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    first = rows(db)
    assert len(first) in (2, 4)  # whole points only: both stages or none
    res = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert f"{len(first) // 2} already stored" in res.stdout
    final = rows(db)
    assert len(final) == len(set(final)) == 6
    assert set(first) <= set(final)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_dask_worker_killed_mid_sweep(tmp_path):
    pytest.importorskip("distributed")
    port = free_port()
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    sched = subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                              "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    workers = []
    try:
        time.sleep(3)
        for _ in range(2):
            workers.append(subprocess.Popen([str(BIN / "dask"), "worker", f"tcp://127.0.0.1:{port}", "--nthreads", "1",
                                             "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"],
                                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env))
        time.sleep(5)
        db = tmp_path / "dask.sqlite"
        sweep = subprocess.Popen([str(BIN / "pinospine"), "sweep", "--model", "articulated", "--speeds", "7.5",
                                  "--stride-frequencies", "3.0,3.3,3.6,3.9,4.2", "--budget", "30",
                                  "--no-refine", "--db", str(db),
                                  "--scheduler", f"tcp://127.0.0.1:{port}", "--quiet"],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        deadline = time.time() + 120
        while time.time() < deadline and not (db.exists() and len(rows(db)) >= 2):
            time.sleep(0.1)  # the first point is stored: both workers are busy with the next ones
        assert sweep.poll() is None and len(rows(db)) < 10
        workers[0].send_signal(signal.SIGKILL)
        out, err = sweep.communicate(timeout=900)
        assert sweep.returncode == 0, err
        final = rows(db)
        assert len(final) == len(set(final)) == 10  # every point, each stored once
    finally:
        for p in workers + [sched]:
            p.kill()
            p.wait()


def test_schedule_takes_the_tail_longest_first():
    from pinospine.sweep import SweepPoint, schedule

    pts = grid(["rigid"], speeds=[7.5], stride_frequencies=[1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8])
    assert [p.stride_frequency for p in pts] == [1.5, 1.4, 1.6, 1.3, 1.7, 1.2, 1.8, 1.1]  # nearest-first
    assert schedule(pts, 1) == pts
    # two workers: the first four keep their order, the last four go longest stride period first
    assert [p.stride_frequency for p in schedule(pts, 2)] == [1.5, 1.4, 1.6, 1.3, 1.1, 1.2, 1.7, 1.8]
    assert sorted(schedule(pts, 8), key=pts.index) == pts  # a permutation, whatever the worker count
    assert [p.stride_frequency for p in schedule(pts, 8)] == [1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8]
    assert schedule([SweepPoint("rigid", 7.5, 1.5)], 2) == [SweepPoint("rigid", 7.5, 1.5)]


def test_start_method_never_forks_a_threaded_process():
    import threading

    from pinospine.sweep import _start_method

    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        assert _start_method() == "spawn"
    finally:
        stop.set()
        t.join()


def test_two_local_workers_store_every_point(tmp_path):
    """A two-worker local sweep (workers forked from this process when it is single-threaded, else
    spawned) stores every point once (two stage rows each), and the point that has no neighbour's
    seed in either order (the longest, taken first) ends where a one-worker sweep ends it."""
    db2, db1 = tmp_path / "two.sqlite", tmp_path / "one.sqlite"
    kw = dict(models=["rigid"], speeds=[7.5], stride_frequencies=[1.5, 1.8, 2.1], budget=4, progress=False,
              refine=False)
    r2 = ps.sweep(db=db2, workers=2, **kw)
    assert not r2.failed and len(r2.done) == 3
    assert len(rows(db2)) == len(set(rows(db2))) == 6
    assert {r[2] for r in rows(db2)} == {1.5, 1.8, 2.1}
    r1 = ps.sweep(db=db1, workers=1, **kw)
    first = {d["stride_frequency"]: d["cost_of_transport"] for d in r1.done}
    two = {d["stride_frequency"]: d["cost_of_transport"] for d in r2.done}
    assert two[1.5] == pytest.approx(first[1.5], rel=1e-9, nan_ok=True)  # no neighbour seed in either run


def test_killing_the_coordinator_leaves_no_worker_behind(tmp_path):
    """kill -9 of a two-worker sweep's coordinating process: its workers notice (the kernel's
    parent-death signal) and exit within seconds."""
    psutil = pytest.importorskip("psutil")
    db = tmp_path / "k.sqlite"
    proc = subprocess.Popen([str(BIN / "pinospine"), "sweep", "--model", "rigid", "--speeds", "7.5",
                             "--stride-frequencies", "1.5,1.8,2.1", "--budget", "3000", "--no-refine", "--workers", "2",
                             "--db", str(db), "--quiet", "--timing", "mean_speed", "--no-joint-limits"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        parent = psutil.Process(proc.pid)
        deadline = time.time() + 60
        children = []
        while time.time() < deadline and len(children) < 2:
            children = parent.children(recursive=True)
            time.sleep(0.2)
        assert len(children) >= 2, "the pool did not start"
        time.sleep(1.0)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        gone, alive = psutil.wait_procs(children, timeout=15)
        assert not alive, [c.pid for c in alive]
    finally:
        if proc.poll() is None:
            proc.kill()


def test_two_sweeps_on_one_database_share_the_points(tmp_path):
    """Two sweeps started together on one database claim points before computing them: each
    point is computed once, by one of them, and both end with every point stored."""
    db = tmp_path / "shared.sqlite"
    args = [str(BIN / "pinospine"), "sweep", "--model", "rigid", "--speeds", "7.5,8.0",
            "--stride-frequencies", "1.5,1.8", "--budget", "20",
            "--no-refine", "--workers", "1", "--db", str(db), "--quiet",
            "--timing", "mean_speed", "--no-joint-limits"]
    a = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(0.5)
    b = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out_a, err_a = a.communicate(timeout=600)
    out_b, err_b = b.communicate(timeout=600)
    assert a.returncode == 0 and b.returncode == 0, err_a + err_b
    computed = [int(o.split(" points computed")[0].split()[-1]) for o in (out_a, out_b)]
    assert sum(computed) == 4, (out_a, out_b)  # nothing computed twice
    assert len(rows(db)) == len(set(rows(db))) == 8


def test_a_point_stored_by_another_sweep_after_the_start_is_not_computed_again(tmp_path):
    """The race the two-sweep test can hit: sweep B listed a point as to-do when it started,
    sweep A stored it (and released its claim) before B reached it. B, claiming it, must see
    the stored gait and skip it, not compute it a second time."""
    from pinospine.formulation import Formulation
    from pinospine.store import ResultStore
    from pinospine.sweep import PointPolicy, SweepPoint, SweepReport, _frontiers, _Runner

    db = tmp_path / "race.sqlite"
    form = Formulation(timing="mean_speed", joint_limits=False)
    ps.sweep(["rigid"], db=db, speeds=[7.5], stride_frequencies=[1.5], budget=20, workers=1,
             progress=False, refine=False, timing="mean_speed", joint_limits=False)  # "sweep A" stored the point
    points = [SweepPoint("rigid", 7.5, 1.5)]
    with ResultStore(db) as store:
        report = SweepReport(str(db), formulation=form)
        frontiers = _frontiers(store, points, points, form)  # "sweep B" listed it before A stored it
        run = _Runner(store, frontiers, PointPolicy(budgets=(20,)), form, False, report, None)
        assert run.next(1) is None  # nothing to compute
        assert report.skipped == points and not report.done
        assert frontiers["rigid"].done[(7.5, 1.5)] == store.get("rigid", 7.5, 1.5, formulation=form).feasible
