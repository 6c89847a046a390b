"""Playback in a real browser: headless Chromium driven by Playwright (the system's browser,
WebGL through SwiftShader). The static page and a live server's page load with no page error
and no failed request, draw non-blank pixels, animate (the clock, the phase label and the
robot move), and the static page makes no network request at all (every request but the page's
own file is blocked and recorded).

Skipped, with the reason, when Playwright (``pip install 'pinospine[browser]'``; never
``playwright install``) or a Chromium executable (``apt-get install chromium``, or the path in
``PINOSPINE_BROWSER``) is missing.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import time

import pytest

import pinospine as ps
from pinospine.cycle import PHASE_LABELS, TRANSITION_LABELS
from pinospine.live_playback import play
from pinospine.playback import gait_page

FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--use-gl=angle",
         "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]  # WebGL without a GPU
LABELS = set(PHASE_LABELS) | set(TRANSITION_LABELS)
TORSO = "viewer.scene_tree.find(['meshcat', 'pinospine', 'lane0', 'robot', 'visuals', 'torso_0']).object.position.x"


def _browser() -> tuple[str | None, str]:
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return None, "Playwright is not installed (pip install 'pinospine[browser]'; never `playwright install`)"
    exe = os.environ.get("PINOSPINE_BROWSER") or next(
        (p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")) if p),
        None)
    if not exe:
        return None, "no Chromium on this machine (apt-get install chromium, or set PINOSPINE_BROWSER to its path)"
    return exe, ""


EXE, WHY = _browser()
pytestmark = pytest.mark.skipif(EXE is None, reason=WHY)


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=EXE, args=FLAGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def gait():
    m = ps.load_model("rigid")
    g = ps.evaluate_gait(m, 7.5, 1.5, ps.default_seed(m, 7.5, 1.5), table=False, samples_per_step=1)
    return json.loads(g.to_json())


class Watch:
    """A page with every page error, console error and failed request recorded."""

    def __init__(self, browser):
        self.page = browser.new_page(viewport={"width": 960, "height": 540})
        self.errors, self.failed, self.requests = [], [], []
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("requestfailed", lambda r: self.failed.append(f"{r.url}: {r.failure}"))
        self.page.on("request", lambda r: self.requests.append(r.url))

    def drawn(self) -> int:
        """Distinct colours in the canvas (a blank or failed WebGL canvas has one or two)."""
        from PIL import Image

        img = Image.open(io.BytesIO(self.page.locator("canvas").first.screenshot())).convert("RGB")
        return len(img.resize((240, 135)).getcolors(maxcolors=240 * 135))

    def watch(self, seconds: float, every: float = 0.1) -> list:
        seen = []
        for _ in range(int(seconds / every)):
            seen.append(self.page.evaluate(f"[window.pinospineTime, {TORSO}, "
                                           "document.getElementById('pinospine-phase0').textContent]"))
            time.sleep(every)
        return seen


def test_static_page_draws_animates_and_requests_nothing(browser, gait, tmp_path):
    path = tmp_path / "stride.html"
    gait_page(gait, path, fps=30, strides=2)
    w = Watch(browser)
    blocked = []
    own = path.resolve().as_uri()

    def route(r):
        if r.request.url == own:
            r.continue_()
        else:
            blocked.append(r.request.url)
            r.abort()

    w.page.route("**/*", route)
    w.page.goto(own)
    w.page.wait_for_function("viewer.animator && viewer.animator.time > 0.05", timeout=30_000)
    seen = w.watch(2.0)
    assert w.errors == [] and blocked == [] and w.requests == [own]
    assert w.failed == []
    assert w.drawn() > 30
    clock = [s[0] for s in seen]
    assert max(clock) > min(clock)  # the animation advances
    assert len({round(s[1], 4) for s in seen}) > 5  # the torso moves
    labels = {s[2] for s in seen}
    assert labels <= LABELS and len(labels) >= 3
    w.page.close()


def test_live_page_draws_and_moves(browser, gait):
    url = play(gait, open_browser=False, port=0)
    try:
        w = Watch(browser)
        foreign = []

        def route(r):
            if r.request.url.startswith(url):
                r.continue_()
            else:
                foreign.append(r.request.url)
                r.abort()

        w.page.route("**/*", route)
        w.page.goto(url)
        w.page.wait_for_function("document.getElementById('pinospine-status').textContent === 'live'",
                                 timeout=30_000)
        w.page.wait_for_function("window.pinospineTime !== undefined", timeout=30_000)
        seen = w.watch(2.0)
        assert w.errors == [] and w.failed == [] and foreign == []
        assert sorted(set(w.requests)) == [url, url + "meshcat.min.js"]
        assert w.drawn() > 30
        assert len({s[0] for s in seen}) > 5 and len({round(s[1], 4) for s in seen}) > 5
        labels = {s[2] for s in seen}
        assert labels <= LABELS and len(labels) >= 3
    finally:
        url.stop()
    w.page.wait_for_function("document.getElementById('pinospine-status').textContent.startsWith('disconnected')",
                             timeout=10_000)
    w.page.close()
