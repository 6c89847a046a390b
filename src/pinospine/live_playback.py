"""Live playback: a meshcat viewer served from this process, on 127.0.0.1 only, driven in real time.

:func:`play` builds the scene of :mod:`pinospine.playback` (the robots drawn by Pinocchio's
``MeshcatVisualizer`` from the URDF's visuals, ground, foot-plant and stance markers, impulse
arrows), serves the page — meshcat's viewer with the text overlay of model, speed, stride
frequency, CoT, phase label and stride time — and a websocket that speaks meshcat's own command
protocol, and moves the scene in real time (or ``slow`` times slower) from a timer, looping
``strides`` strides. Everything runs on one background thread of this process; ``stop()``
closes the sockets and ends the thread, so nothing is left behind.

Why not meshcat's own server: meshcat 0.3.2's ``meshcat.servers.zmqserver`` runs as a
separate process whose web server listens on every interface (tornado's ``listen(port)``
without an address) while it prints a 127.0.0.1 URL, and its scene tree keeps every
``set_property`` it is sent, so a long playback grows without bound and a page that connects
late replays all of it. This server listens on the address asked for (127.0.0.1 unless the
caller names another) and keeps only the latest command per node and property, which is what
a page that connects later is sent.
"""

from __future__ import annotations

import atexit
import errno
import json
import math
import os
import sys
import threading
import time

from .errors import PinospineError
from .playback import Scene, _viewer_source, page, playable

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 7000  # meshcat's; the next free one of the following PORT_TRIES is taken
PORT_TRIES = 100


class _Window:
    """meshcat's "window" for the live server: the latest message per node and property (what a
    page that connects is sent first) and the open pages the changes are forwarded to, one frame
    in one websocket message (so that a page never draws half a frame). Written to from the
    server's thread only once the server runs."""

    def __init__(self):
        self.latest: dict = {}
        self.sockets: set = set()
        self.batch: list[bytes] = []

    def send(self, command) -> None:  # meshcat.Visualizer's interface
        import umsgpack

        data = command.lower()
        message = umsgpack.packb(data)
        key = (data["type"], data.get("path"), data.get("property"))
        if self.latest.get(key) != message:
            self.latest[key] = message
            self.batch.append(message)

    def flush(self, text: str | None = None) -> None:
        """Send the commands gathered since the last flush (and a text message) to every page."""
        frame, self.batch = _frame(self.batch), []
        for ws in list(self.sockets):
            if len(frame):
                self.write(ws, frame)
            if text is not None:
                self.write(ws, text)
        if text is not None:
            self.latest[("text",)] = text

    def replay(self, ws) -> None:
        self.write(ws, _frame([m for m in self.latest.values() if isinstance(m, bytes)]))
        if ("text",) in self.latest:
            self.write(ws, self.latest[("text",)])

    def write(self, ws, message) -> None:
        from tornado.websocket import WebSocketClosedError

        try:
            ws.write_message(message, binary=isinstance(message, bytes))
        except WebSocketClosedError:
            self.sockets.discard(ws)


def _frame(messages: list[bytes]) -> bytes:
    """meshcat commands in one websocket message: each one's length (4 bytes, big-endian), then it."""
    return b"".join(len(m).to_bytes(4, "big") + m for m in messages)


LOOPBACK_NAMES = ("127.0.0.1", "localhost", "::1", "[::1]")


def _handlers(names: tuple[str, ...] | None):
    """The page's and the websocket's handlers; ``names``: the Host names answered (None: any),
    so that a page of another site reaching a loopback server through a DNS name is refused."""
    import tornado.web
    import tornado.websocket

    def check_host(handler):
        if names is not None and handler.request.host_name not in names:
            raise tornado.web.HTTPError(403)

    class Static(tornado.web.RequestHandler):
        def initialize(self, body: bytes, ctype: str):
            self.body, self.ctype = body, ctype

        def prepare(self):
            check_host(self)

        def get(self):
            self.set_header("Content-Type", self.ctype)
            self.set_header("Cache-Control", "no-store")
            self.write(self.body)

    class Socket(tornado.websocket.WebSocketHandler):  # the default same-origin check is kept
        def initialize(self, window: _Window):
            self.window = window

        def prepare(self):
            check_host(self)

        def open(self):
            self.window.sockets.add(self)
            self.window.replay(self)

        def on_message(self, message):
            pass

        def on_close(self):
            self.window.sockets.discard(self)

    return Static, Socket


def _bind(host: str, port: int | None) -> list:
    """Listening sockets on ``host`` (every address it resolves to) at ``port`` (None: the first
    free one from DEFAULT_PORT on; 0: one the system picks)."""
    import socket

    import tornado.netutil

    tries = [port] if port is not None else range(DEFAULT_PORT, DEFAULT_PORT + PORT_TRIES)
    for p in tries:
        try:
            return tornado.netutil.bind_sockets(p, address=host)
        except socket.gaierror as exc:
            raise PinospineError(f"--host: cannot listen on {host!r}: {exc.strerror or exc}") from exc
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE and port is None:
                continue
            raise PinospineError(f"--port: cannot listen on {host}:{p}: {exc.strerror or exc}") from exc
    raise PinospineError(f"--port: no free port in {DEFAULT_PORT}-{DEFAULT_PORT + PORT_TRIES - 1} on {host}")


def _url_host(host: str) -> str:
    if host in ("", "0.0.0.0"):
        return "127.0.0.1"
    if host == "::":
        return "[::1]"
    return f"[{host}]" if ":" in host else host


class LivePlayback:
    """A running live playback of one gait, or two side by side (``gaits``): its ``url``, the
    ``host`` and ``port`` it listens on; :meth:`stop` (or leaving a ``with`` block) shuts it
    down. Parameters as :func:`play`."""

    def __init__(self, gaits, *, slow: float = 1.0, strides: int = 3, follow: bool = True, fps: float = 30.0,
                 host: str = DEFAULT_HOST, port: int | None = None):
        import meshcat

        for name, v in (("slow", slow), ("fps", fps)):
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
                raise PinospineError(f"{name} must be a positive finite number, got {v!r}")
        if isinstance(strides, bool) or not isinstance(strides, int) or strides < 1:
            raise PinospineError(f"strides must be a positive integer, got {strides!r}")
        self.scene = Scene([playable(g) for g in gaits], strides=strides, follow=follow)
        self.slow, self.fps = float(slow), float(fps)
        self._window = _Window()
        self._vis = meshcat.Visualizer(window=self._window)
        self.scene.setup(self._vis)
        self.scene.draw(self._vis, 0.0)
        self._window.flush(json.dumps({"t": 0.0}))
        self._page = page(self.scene.info(slow=self.slow, live=True), viewer_script="meshcat.min.js").encode()
        self._sockets = _bind(host, port)
        self.host, self.port = host, int(self._sockets[0].getsockname()[1])
        self.url = f"http://{_url_host(host)}:{self.port}/"
        self.frames = 0
        self._loop = self._server = self._timer = self._error = None
        self._ready, self._lock = threading.Event(), threading.Lock()
        self._thread = threading.Thread(target=self._serve, name=f"pinospine-playback-{self.port}", daemon=True)
        self._thread.start()
        self._ready.wait(30.0)
        if self._error is not None:
            raise PinospineError(f"playback: the server did not start: {self._error}") from self._error
        atexit.register(self.stop)

    # ------------------------------------------------------------------ the server's thread
    def _serve(self) -> None:
        import asyncio

        import tornado.httpserver
        import tornado.ioloop
        import tornado.web

        loop = asyncio.new_event_loop()
        asyncio.set_event_loop(loop)
        try:
            self._loop = tornado.ioloop.IOLoop.current()
            static, socket_handler = _handlers(LOOPBACK_NAMES if self.host in LOOPBACK_NAMES else None)
            app = tornado.web.Application([
                (r"/", static, {"body": self._page, "ctype": "text/html; charset=utf-8"}),
                (r"/meshcat.min.js", static, {"body": _viewer_source().read_bytes(),
                                              "ctype": "application/javascript"}),
                (r"/ws", socket_handler, {"window": self._window}),
            ], log_function=lambda handler: None)  # no access log on the command's terminal
            self._server = tornado.httpserver.HTTPServer(app)
            self._server.add_sockets(self._sockets)
            self._t0 = time.monotonic()
            self._timer = tornado.ioloop.PeriodicCallback(self._tick, 1000.0 / self.fps)
            self._timer.start()
        except Exception as exc:  # noqa: BLE001 - handed to the starting thread
            self._error = exc
            for s in self._sockets:
                s.close()
            loop.close()
            self._ready.set()
            return
        self._ready.set()
        try:
            loop.run_forever()
        finally:
            for s in self._sockets:
                s.close()
            self._loop.close(all_fds=True)

    def _tick(self) -> None:
        t = ((time.monotonic() - self._t0) / self.slow) % self.scene.duration
        try:
            self.scene.draw(self._vis, t)
        except Exception as exc:  # noqa: BLE001 - said once, not at every frame
            print(f"pinospine: error: playback stopped moving at t = {t:.4f} s: {exc}", file=sys.stderr)
            self._timer.stop()
            return
        self._window.flush(json.dumps({"t": round(t, 6)}))
        self.frames += 1

    async def _shutdown(self) -> None:
        import asyncio

        self._timer.stop()
        self._server.stop()  # no new connections: the listening sockets are closed
        for ws in list(self._window.sockets):
            ws.close(1001, "the playback server stopped")
        try:
            await asyncio.wait_for(self._server.close_all_connections(), 2.0)
        except TimeoutError:
            pass
        asyncio.get_running_loop().stop()

    # ------------------------------------------------------------------ the caller's side
    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def stop(self, timeout: float = 10.0) -> None:
        """Stop serving: close the pages' connections and the listening sockets, end the thread."""
        with self._lock:
            if self._thread.is_alive() and self._loop is not None:
                self._loop.add_callback(self._shutdown)
                self._thread.join(timeout)
        atexit.unregister(self.stop)

    close = stop

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the playback stops (or ``timeout`` s); True if it has stopped."""
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()

    def __repr__(self) -> str:
        return f"<LivePlayback {self.url} {'running' if self.running else 'stopped'}>"


class PlaybackURL(str):
    """The viewer URL that :func:`play` returns: a ``str``, with the running playback as
    ``playback`` and its :meth:`stop` / :meth:`close` / :meth:`wait` (also a context manager)."""

    playback: LivePlayback

    def __new__(cls, playback: LivePlayback):
        obj = super().__new__(cls, playback.url)
        obj.playback = playback
        return obj

    def stop(self) -> None:
        self.playback.stop()

    close = stop

    def wait(self, timeout: float | None = None) -> bool:
        return self.playback.wait(timeout)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()


def open_in_browser(url: str) -> bool:
    """Open ``url`` in the desktop's browser, if there is a desktop (never a text-mode browser
    in the terminal); True if one was asked to open it."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return False
    import webbrowser

    try:
        return bool(webbrowser.open(url, new=2))
    except webbrowser.Error:
        return False


def play(gait, *, compare=None, slow: float = 1.0, strides: int = 3, follow: bool = True, fps: float = 30.0,
         host: str = DEFAULT_HOST, port: int | None = None, open_browser: bool = True) -> PlaybackURL:
    """Play ``gait`` live in a meshcat viewer served from this process and return its URL.

    Parameters
    ----------
    gait, compare : GaitResult, LoadedGait, dict or path
        The gait (and another to play beside it, time-aligned by stride fraction). A stored
        gait without trajectories is re-evaluated from its decision vector.
    slow : float
        Play that many times slower than real time.
    strides : int
        Strides played in sequence before the loop starts again.
    follow : bool
        Keep the camera on the body (the ground streams past) instead of a wide, still view.
    fps : float
        Updates sent to the page per second.
    host, port : str, int or None
        Where to listen: 127.0.0.1 (loopback only) unless another address is named; port None
        takes the first free one from 7000 on, 0 one the system picks.
    open_browser : bool
        Open the URL in the desktop's browser (never a text-mode one).

    Returns
    -------
    PlaybackURL
        The URL (a ``str``); its ``stop()`` shuts the server down (so does leaving the
        interpreter, or a ``with`` block).
    """
    pb = LivePlayback([gait] + ([] if compare is None else [compare]), slow=slow, strides=strides, follow=follow,
                      fps=fps, host=host, port=port)
    if open_browser:
        open_in_browser(pb.url)
    return PlaybackURL(pb)


__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "LivePlayback", "PlaybackURL", "open_in_browser", "play"]
