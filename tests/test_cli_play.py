"""``pinospine play --no-browser`` as a user runs it: a subprocess that prints a URL which
answers on 127.0.0.1 only, has no child process (the server is its own thread), and exits 0
after Ctrl-C (SIGINT) with its port closed: nothing is left behind."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import urllib.request
from pathlib import Path

import pytest
from test_live_playback import listening, refused

import pinospine as ps


@pytest.fixture(scope="module")
def gait():
    m = ps.load_model("rigid")
    g = ps.evaluate_gait(m, 7.5, 1.5, ps.default_seed(m, 7.5, 1.5), table=False, samples_per_step=1)
    return json.loads(g.to_json())


def _children(pid: int) -> list[int]:
    try:
        import psutil

        return [c.pid for c in psutil.Process(pid).children(recursive=True)]
    except ImportError:
        kids = []
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                kids.append(int(stat.parent.name))
        return kids


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_cli_play_no_browser_and_ctrl_c(gait, tmp_path):
    path = tmp_path / "g.json"
    path.write_text(json.dumps(gait))
    proc = subprocess.Popen([sys.executable, "-m", "pinospine.cli", "play", str(path), "--no-browser", "--port", "0",
                             "--slow", "3"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONWARNINGS": "ignore"})
    try:
        line = {}
        reader = threading.Thread(target=lambda: line.setdefault("out", proc.stdout.readline()), daemon=True)
        reader.start()
        reader.join(120)
        match = re.search(r"http://127\.0\.0\.1:(\d+)/", line.get("out", ""))
        assert match, (line, proc.poll())
        url, port = match.group(0), int(match.group(1))
        assert "rigid 7.5 m/s 1.5/s" in line["out"] and "Ctrl-C" in line["out"]
        with urllib.request.urlopen(url, timeout=10) as r:
            assert r.status == 200 and "MeshCat.Viewer" in r.read().decode("utf-8")
        assert listening(port) == ["127.0.0.1"]
        assert _children(proc.pid) == []  # the server is this process's own thread: nothing to leave behind
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert "playback stopped" in err and "Traceback" not in err and "leaked" not in err
    assert not _alive(proc.pid) and listening(port) == [] and refused("127.0.0.1", port)


def test_the_api_is_exported():
    import pinospine.live_playback

    assert ps.play is pinospine.live_playback.play and "play" in ps.__all__
