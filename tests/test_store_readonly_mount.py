"""A results database on a read-only mount (issue: bad input and faults): it opens for `show`
and `export` whether it was closed cleanly or its last rows still sit in its WAL (with the
WAL's -shm file beside it); a WAL without its -shm file, which SQLite cannot read on a
read-only mount, is refused with one line saying so instead of being read as if empty.

Needs a real read-only bind mount: run as root where ``mount`` is allowed (CI and this
machine); skipped with the reason otherwise (file modes do not stop root, so a chmod test
proves nothing there)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from test_store import row

from pinospine.store import ResultStore


def _can_mount(tmp: Path) -> str | None:
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return "needs root and mount(8) for a read-only bind mount"
    a, b = tmp / "probe_src", tmp / "probe_mnt"
    a.mkdir()
    b.mkdir()
    try:
        subprocess.run(["mount", "--bind", str(a), str(b)], check=True, capture_output=True)
    except (subprocess.CalledProcessError, OSError) as exc:
        return f"bind mounts are not allowed here ({exc})"
    subprocess.run(["umount", str(b)], capture_output=True)
    return None


@pytest.fixture
def readonly_mount(tmp_path):
    why = _can_mount(tmp_path)
    if why:
        pytest.skip(why)
    src, mnt = tmp_path / "src", tmp_path / "mnt"
    src.mkdir()
    mnt.mkdir()

    def mount():
        subprocess.run(["mount", "--bind", str(src), str(mnt)], check=True)
        subprocess.run(["mount", "-o", "remount,bind,ro", str(mnt)], check=True)
        return mnt

    yield src, mount
    subprocess.run(["umount", str(mnt)], capture_output=True)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "pinospine.cli", *args], capture_output=True, text=True, timeout=120)


def _wal_database(tmp_path: Path, src: Path, name: str, shm: bool) -> None:
    """A database whose last point sits in its WAL (copied while its writer is open, as after a
    crash), with or without the -shm file."""
    work = tmp_path / "work.sqlite"
    with ResultStore(work) as s:
        s.put_point([row(stage="selection"), row()])
        s.conn.execute("PRAGMA wal_autocheckpoint=0")
        s.put_point([row(speed=8.0, stage="selection"), row(speed=8.0)])
        for ext in ("", "-wal") + (("-shm",) if shm else ()):
            shutil.copy(f"{work}{ext}", src / f"{name}{ext}")


def test_show_and_export_read_a_database_on_a_readonly_mount(tmp_path, readonly_mount):
    src, mount = readonly_mount
    with ResultStore(src / "clean.sqlite") as s:
        s.put_point([row(stage="selection"), row()])
    _wal_database(tmp_path, src, "wal.sqlite", shm=True)
    before = {p.name: p.read_bytes() for p in src.iterdir()}
    mnt = mount()
    with pytest.raises(OSError):
        (mnt / "probe").write_text("x")  # the mount is read-only indeed
    for name, speeds in (("clean.sqlite", {"7.5"}), ("wal.sqlite", {"7.5", "8.0"})):
        shown = _cli("show", "--db", str(mnt / name), "--format", "json")
        assert shown.returncode == 0, shown.stderr
        assert "Traceback" not in shown.stderr
        out = tmp_path / f"{name}.csv"
        exported = _cli("export", "--db", str(mnt / name), "--format", "csv", "--out", str(out))
        assert exported.returncode == 0, exported.stderr
        text = out.read_text()
        for sp in speeds:  # every point, the ones still in the WAL included
            assert f",{sp}," in text, (name, text)
    assert {p.name: p.read_bytes() for p in src.iterdir()} == before  # nothing written


def test_a_wal_without_its_shm_file_on_a_readonly_mount_is_refused_with_the_reason(tmp_path, readonly_mount):
    src, mount = readonly_mount
    _wal_database(tmp_path, src, "wal.sqlite", shm=False)
    mnt = mount()
    shown = _cli("show", "--db", str(mnt / "wal.sqlite"))
    assert shown.returncode == 2
    assert "Traceback" not in shown.stderr
    lines = [ln for ln in shown.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "wal.sqlite-wal" in lines[0] and "read-only" in lines[0], shown.stderr
