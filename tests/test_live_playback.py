"""Live playback (no browser needed): ``ps.play`` serves meshcat's viewer with the text
overlay and a websocket speaking meshcat's command protocol, on 127.0.0.1 only unless another
host is named, moves the scene in real time and shuts down cleanly (the command line:
tests/test_cli_play.py)."""

from __future__ import annotations

import asyncio
import json
import re
import socket
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest
import umsgpack

import pinospine as ps
from pinospine.live_playback import LivePlayback, PlaybackURL, play


@pytest.fixture(scope="module")
def gait():
    m = ps.load_model("rigid")
    g = ps.evaluate_gait(m, 7.5, 1.5, ps.default_seed(m, 7.5, 1.5), table=False, samples_per_step=1)
    return json.loads(g.to_json())


def listening(port: int) -> list[str]:
    """The local addresses that sockets listen on at ``port`` (any process of this machine)."""
    try:
        import psutil
    except ImportError:
        psutil = None
    if psutil is not None:
        try:
            return sorted(c.laddr.ip for c in psutil.net_connections(kind="tcp")
                          if c.status == psutil.CONN_LISTEN and c.laddr.port == port)
        except psutil.AccessDenied:
            pass
    out = []
    for name, size in (("/proc/net/tcp", 4), ("/proc/net/tcp6", 16)):
        if not Path(name).exists():
            continue
        for line in Path(name).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.split(":")
            if state == "0A" and int(p, 16) == port:  # 0A: LISTEN
                raw = bytes.fromhex(addr)
                raw = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))  # little-endian words
                out.append(socket.inet_ntop(socket.AF_INET if size == 4 else socket.AF_INET6, raw))
    return sorted(out)


def other_addresses() -> list[str]:
    """This machine's IPv4 addresses that are not loopback."""
    try:
        import psutil

        return [a.address for addrs in psutil.net_if_addrs().values() for a in addrs
                if a.family == socket.AF_INET and not a.address.startswith("127.")]
    except ImportError:
        try:
            return [a for a in socket.gethostbyname_ex(socket.gethostname())[2] if not a.startswith("127.")]
        except OSError:
            return []


def refused(host: str, port: int) -> bool:
    try:
        socket.create_connection((host, port), timeout=2).close()
    except OSError:
        return True
    return False


def frames(message: bytes) -> list[dict]:
    """The meshcat commands of one websocket message (each one's length, 4 bytes, then it)."""
    out, i = [], 0
    while i < len(message):
        n = int.from_bytes(message[i:i + 4], "big")
        out.append(umsgpack.unpackb(message[i + 4:i + 4 + n]))
        i += 4 + n
    return out


def test_play_serves_on_loopback_only_and_stops_cleanly(gait):
    url = play(gait, open_browser=False, port=0, slow=2)
    pb = url.playback
    try:
        assert isinstance(url, PlaybackURL) and isinstance(url, str)
        assert re.fullmatch(r"http://127\.0\.0\.1:\d+/", url) and pb.port == int(url.rsplit(":", 1)[1][:-1])
        page = urllib.request.urlopen(url, timeout=10).read().decode("utf-8")
        assert "MeshCat.Viewer" in page and 'src="meshcat.min.js"' in page and 'id="pinospine-phase0"' in page
        assert "rigid · 7.5 m/s · 1.5 strides/s · CoT" in page and "2× slower than real time" in page
        assert len(urllib.request.urlopen(url + "meshcat.min.js", timeout=10).read()) > 500_000
        assert listening(pb.port) == ["127.0.0.1"]  # loopback only, not 0.0.0.0 / [::] as meshcat's server
        foreign = urllib.request.Request(url, headers={"Host": f"rebound.example:{pb.port}"})
        with pytest.raises(urllib.error.HTTPError, match="403"):  # a page of another site, through a DNS name
            urllib.request.urlopen(foreign, timeout=10)
        for addr in other_addresses():
            assert refused(addr, pb.port), addr
        n = pb.frames
        time.sleep(0.4)
        assert pb.frames > n  # the timer moves the scene
    finally:
        url.stop()
    assert not pb.running
    assert listening(pb.port) == [] and refused("127.0.0.1", pb.port)
    assert not [t for t in threading.enumerate() if t.name.startswith("pinospine-playback")]
    url.stop()  # twice is harmless


def test_the_websocket_speaks_meshcat(gait):
    from tornado.websocket import websocket_connect

    with LivePlayback([gait, gait], port=0, fps=40) as pb:
        async def talk():
            ws = await websocket_connect(pb.url.replace("http://", "ws://") + "ws")
            first = await ws.read_message()  # the scene so far, in one message
            texts, moves = [], []
            while len(texts) < 3 or len(moves) < 4:
                m = await asyncio.wait_for(ws.read_message(), 10)
                if isinstance(m, str):
                    texts.append(json.loads(m))
                else:
                    moves += [c for c in frames(m) if c["type"] == "set_transform" and "torso_0" in c["path"]]
            ws.close()
            return frames(first), texts, moves

        scene, texts, moves = asyncio.run(talk())
    objects = {c["path"] for c in scene if c["type"] == "set_object"}
    for lane in ("lane0", "lane1"):  # two lanes: the robots drawn by Pinocchio's MeshcatVisualizer, the impulses
        assert f"/meshcat/pinospine/{lane}/robot/visuals/torso_0" in objects
        assert any(p.startswith(f"/meshcat/pinospine/{lane}/impulses/1b2/") for p in objects)
        assert f"/meshcat/pinospine/{lane}/stance" in objects
    props = {(c["path"], c["property"]): c["value"] for c in scene if c["type"] == "set_property"}
    assert props[("/Cameras/default/rotated/<object>", "fov")] == 40.0
    times = [t["t"] for t in texts]  # the clock of the overlay, then the moves of each frame
    assert len(set(times)) >= 2 and all(0 <= t <= pb.scene.duration for t in times)
    assert len({tuple(c["matrix"]) for c in moves}) >= 2
    assert not pb.running


def test_an_explicit_host_is_honoured(gait):
    with LivePlayback([gait], host="0.0.0.0", port=0) as pb:
        assert listening(pb.port) == ["0.0.0.0"] and pb.url.startswith("http://127.0.0.1:")
    with pytest.raises(ps.PinospineError, match="--port: cannot listen"):
        with socket.socket() as busy:
            busy.bind(("127.0.0.1", 0))
            busy.listen()
            LivePlayback([gait], port=busy.getsockname()[1])
    with pytest.raises(ps.PinospineError, match="slow must be a positive finite number"):
        LivePlayback([gait], slow=0)
