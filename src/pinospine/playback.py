"""Browser playback of a gait with meshcat: the scene, and the self-contained static page.

The scene (:class:`Scene`) is built from gait JSON documents alone, so a page can be re-made
from stored results: each gait gets a lane with a ground track, its robot drawn by
Pinocchio's own ``MeshcatVisualizer`` from the URDF's visuals, the foot-plant markers, a
marker on the stance foot and, at each transition, its impulses drawn as arrows scaled by
magnitude (the ground impulse straight from the foot, each joint and ankle impulse as an arc
about its joint whose sweep grows with the impulse, counter-clockwise positive as in
CONVENTIONS §2). Two gaits play side by side in two lanes, time-aligned by stride fraction.
``follow=True`` (default) puts each lane on a treadmill: the camera stays on the body and the
ground streams past; ``follow=False`` keeps the ground still and the body runs through a wide
view.

:func:`gait_page` records the scene's meshcat commands and an animation of several strides and
inlines them with meshcat's viewer script into one HTML file that plays in any browser with no
server; the model, speed, stride frequency, CoT, the current phase (or transition) label and
the stride time are shown as text over the scene. :mod:`pinospine.live_playback` serves the
same scene and page from a loopback-only server, driven in real time from Python.
"""

from __future__ import annotations

import base64
import html as _html_text
import json
import math
from pathlib import Path

import numpy as np

from .cycle import STANCE_FOOT, TRANSITION_FOOT, TRANSITION_LABELS
from .documents import gait_document
from .errors import PinospineError
from .models import load_model

WINDOW = 0.12  # a transition's label and arrows show for this share of the stride (at most half the gap to the next)
LEG = 0.6  # m: the dissertation's leg (l1 + l2); lengths below are for it and scale with a model's leg
FORCE_ARROW = 0.45  # m: length of the largest ground impulse's arrow
ARC_SWEEP = 1.7 * math.pi  # rad: sweep of the largest joint or ankle impulse's arc
ARC_RADIUS = {"joint": 0.075, "ankle": 0.05}  # m
COLOURS = {"force": 0xc2185b, "joint": 0x6a1b9a, "ankle": 0x00838f, "stance": 0xffd600,
           "front": 0x1565c0, "rear": 0xc62828}  # plant markers in the colours of the legs
LANE_COLOURS = (0x9aa7b4, 0xb9a58f)  # the ground track of the first and second lane
FOV = 40.0  # degrees, vertical
_XZ = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # (x, z) @ _XZ = (x, y = 0, z)


class _Recorder:
    """A meshcat "window" that keeps every command instead of sending it to a server."""

    def __init__(self):
        self.commands: list[bytes] = []

    def send(self, command) -> None:
        import umsgpack

        self.commands.append(umsgpack.packb(command.lower()))


def stride_frames(doc: dict, fps: float = 60.0, strides: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and thesis configurations resampled at ``fps`` over ``strides`` strides."""
    t, q = _samples(doc)
    period, sl = t[-1], doc["stride_length"]
    times = np.arange(0.0, strides * period, 1.0 / fps)
    local = np.mod(times, period)
    k = np.floor(times / period + 1e-12)
    frames = np.column_stack([np.interp(local, t, q[:, j]) for j in range(q.shape[1])])
    frames[:, 0] += k * sl
    return times, frames


def _samples(doc: dict) -> tuple[np.ndarray, np.ndarray]:
    """One stride's trajectory samples (times from the apex, configurations), phases joined."""
    ts, qs = [], []
    t0 = 0.0
    for p in doc["phases"]:
        tr = p.get("trajectory")
        if tr is None:
            raise PinospineError("gait: the document has no trajectories (write it with trajectories, or "
                                 "re-evaluate it with ps.reevaluate)")
        ts.append(t0 + np.asarray(tr["t"], dtype=float))
        qs.append(np.asarray(tr["q"], dtype=float))
        t0 += p["duration"]
    t, idx = np.unique(np.concatenate(ts), return_index=True)  # phase ends meet phase starts
    q = np.concatenate(qs)[idx]
    t[-1] = t0
    return t, q


def playable(gait) -> dict:
    """The validated document of ``gait`` (GaitResult, LoadedGait, dict or path) with its
    trajectories, re-evaluated from its decision vector when it carries none (a stored gait)."""
    from .gait import reevaluate

    doc = gait_document(gait)
    if not doc.get("complete", True) or len(doc["phases"]) != 5:
        raise PinospineError("gait: the stride is incomplete (not every phase was reached): nothing to play")
    if any(p.get("trajectory") is None for p in doc["phases"]):
        doc = reevaluate(doc).to_dict(trajectories=True)
        if not doc.get("complete", True):
            raise PinospineError("gait: the stored gait no longer re-evaluates to a complete stride")
    return doc


def timeline(doc: dict) -> dict:
    """One stride's labels in stride time: ``segments`` [[start, end, label], ...] covering
    [0, period) (a transition's label for its window right after it, the phase's label
    otherwise); ``windows`` {transition: (start, end)}; ``phases`` [[start, end, label], ...]."""
    durations = [p["duration"] for p in doc["phases"]]
    ends = np.cumsum(durations)
    period = float(ends[-1])
    starts = np.concatenate([[0.0], ends[:-1]])  # the same numbers as the ends: no gap between phases
    at = {lab: float(e) % period for lab, e in zip(TRANSITION_LABELS, ends, strict=True)}  # 1a1b at 0
    order = sorted(TRANSITION_LABELS, key=lambda lab: at[lab])
    windows = {}
    for i, lab in enumerate(order):
        nxt = at[order[(i + 1) % len(order)]] + (period if i + 1 == len(order) else 0.0)
        windows[lab] = (at[lab], at[lab] + min(WINDOW * period, 0.5 * (nxt - at[lab])))
    phases = [[float(s), float(e), p["label"]] for s, e, p in zip(starts, ends, doc["phases"], strict=True)]
    segments = []
    for s, e, lab in phases:
        inside = [(w, tr) for tr, w in windows.items() if s - 1e-12 <= w[0] < e - 1e-12]
        cut = s
        for (w0, w1), tr in sorted(inside):
            segments.append([w0, w1, tr])
            cut = w1
        segments.append([cut, e, lab])
    return {"period": period, "segments": segments, "windows": windows, "phases": phases}


def _flat(points2d: np.ndarray, faces, y: float):
    import meshcat.geometry as mg

    v = np.column_stack([points2d[:, 0], np.full(len(points2d), y), points2d[:, 1]])
    return mg.TriangularMeshGeometry(v, np.asarray(faces))


def arrow_mesh(vec, width: float = 0.018, y: float = -0.1):
    """A flat straight arrow from the origin along ``vec`` (x, z), in the x-z plane at ``y``."""
    vec = np.asarray(vec, dtype=float)
    length = float(np.hypot(*vec))
    u = vec / length
    n = np.array([-u[1], u[0]])
    head = min(0.4 * length, 4.0 * width)
    base = (length - head) * u
    p = np.array([0.5 * width * n, -0.5 * width * n, base - 0.5 * width * n, base + 0.5 * width * n,
                  base + 1.6 * width * n, base - 1.6 * width * n, length * u])
    return _flat(p, [[0, 1, 2], [0, 2, 3], [4, 5, 6]], y)


def arc_mesh(sweep: float, radius: float, width: float = 0.014, y: float = -0.1, start: float = 0.5 * math.pi):
    """A flat arc arrow about the origin in the x-z plane at ``y``: from angle ``start`` (from
    +x towards +z) through ``sweep`` radians (positive: counter-clockwise), head at its end."""
    head = min(0.6 * abs(sweep), 5.0 * width / radius)
    body = sweep - math.copysign(head, sweep)
    n = max(2, int(abs(body) / 0.15) + 1)
    a = start + np.linspace(0.0, body, n)
    ring = np.vstack([np.column_stack([np.cos(a), np.sin(a)]) * (radius + 0.5 * width),
                      np.column_stack([np.cos(a), np.sin(a)]) * (radius - 0.5 * width)])
    faces = [f for i in range(n - 1) for f in ([i, i + 1, n + i], [i + 1, n + i + 1, n + i])]
    ae = start + body
    tip = start + sweep
    extra = np.array([[math.cos(ae), math.sin(ae)], [math.cos(ae), math.sin(ae)],
                      [math.cos(tip), math.sin(tip)]]) * np.array([[radius + 1.6 * width], [radius - 1.6 * width],
                                                                    [radius]])
    faces.append([2 * n, 2 * n + 1, 2 * n + 2])
    return _flat(np.vstack([ring, extra]), faces, y)


def _T(xyz) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = xyz
    return T


class _Lane:
    """One gait in the scene: its model and viewer, its samples, labels, plants and impulses."""

    def __init__(self, doc: dict, index: int, y: float):
        from pinocchio.visualize import MeshcatVisualizer

        self.doc, self.index, self.y = doc, index, y
        self.model = load_model(doc["model"])
        if self.model.visual_model is None:
            raise PinospineError(f"gait: model {doc['model']!r} has no visual geometry to draw")
        self.viz = MeshcatVisualizer(self.model.pin_model, None, self.model.visual_model)
        self.node = f"pinospine/lane{index}"
        self.t, self.q = _samples(doc)
        self.tl = timeline(doc)
        self.period, self.sl, self.speed = self.tl["period"], float(doc["stride_length"]), float(doc["speed"])
        self.x0 = float(np.mean(self.q[:, 0] - self.speed * self.t))  # the body's mean place at t = 0
        self.plants = {}  # foot -> (time in the stride, x, z) of its touchdown
        for p, (s, _, lab) in zip(doc["phases"], self.tl["phases"], strict=True):
            if lab in STANCE_FOOT:
                foot = STANCE_FOOT[lab]
                self.plants[foot] = (s, *self.model.points(p["q0"])[f"foot_{foot}"])
        self.impulses = []  # (transition, name, kind, point, value: [Fx, Fz] or a scalar)
        for tr in doc["transitions"]:
            imp = tr["impulses"]
            foot = TRANSITION_FOOT[tr["label"]]
            if imp.get("force") is not None:
                self.impulses.append((tr["label"], "ground", "force", f"foot_{foot}", np.asarray(imp["force"], float)))
            if imp.get("ankle") is not None:
                self.impulses.append((tr["label"], "ankle", "ankle", f"foot_{foot}", float(imp["ankle"])))
            for joint, v in (imp.get("joints") or {}).items():
                if v is not None:
                    self.impulses.append((tr["label"], joint, "joint", joint, float(v)))

    def q_at(self, t: float) -> np.ndarray:
        """The configuration ``t`` seconds after the first apex (later strides run on by SL)."""
        k = math.floor(t / self.period + 1e-12)
        local = t - k * self.period
        q = np.array([np.interp(local, self.t, self.q[:, j]) for j in range(self.q.shape[1])])
        q[0] += k * self.sl
        return q

    def phase_at(self, local: float) -> str:
        return next((lab for s, e, lab in self.tl["phases"] if s - 1e-9 <= local < e - 1e-9), self.tl["phases"][-1][2])

    def title(self) -> str:
        d = self.doc
        cot = d.get("cost_of_transport")
        text = (f"{d['model']} · {d['speed']:g} m/s · {d['stride_frequency']:g} strides/s · "
                f"CoT {'-' if cot is None else format(cot, '.3f')}")
        return text if d.get("feasible", True) else text + " (infeasible)"


class Scene:
    """The meshcat scene of one gait, or of two side by side (``docs``: validated documents
    with trajectories, :func:`playable`). Times are the first gait's: ``duration`` is
    ``strides`` of its strides; the second runs at the same stride fraction."""

    def __init__(self, docs: list[dict], strides: int = 3, follow: bool = True):
        if not 1 <= len(docs) <= 2:
            raise PinospineError(f"playback: one gait, or two to compare, got {len(docs)}")
        self.lanes = [_Lane(d, i, 0.0) for i, d in enumerate(docs)]
        legs = []
        for ln in self.lanes:  # legs straight down: the hip-to-foot distance is the leg's length
            p = ln.model.points(np.zeros(ln.model.n))
            legs.append(float(np.hypot(*(p["hip_rear"] - p["foot_rear"]))))
        self.scale = s = float(np.clip(max(legs) / LEG, 0.2, 5.0))  # camera, lanes, markers, arrows
        if len(docs) == 2:
            self.lanes[0].y, self.lanes[1].y = -0.75 * s, 0.75 * s
        self.strides, self.follow = int(strides), bool(follow)
        self.duration = self.strides * self.lanes[0].period
        forces = [float(np.hypot(*v)) for ln in self.lanes for (_, _, k, _, v) in ln.impulses if k == "force"]
        torques = [abs(v) for ln in self.lanes for (_, _, k, _, v) in ln.impulses if k != "force"]
        self.force_max = max(forces, default=1.0) or 1.0
        self.torque_max = max(torques, default=1.0) or 1.0
        # the camera aims at half the body's height (two lanes: a little higher, so both sit below the text)
        self.h = 0.5 * float(np.mean(self.lanes[0].q[:, 1])) + (0.25 * s if len(docs) == 2 else 0.0)
        self.run = self.strides * max(ln.sl for ln in self.lanes)

    # ------------------------------------------------------------------ what is drawn once
    def setup(self, vis) -> None:
        """Draw the static scene into the meshcat visualizer ``vis``: camera, background, ground,
        robots (hidden impulse arrows, plant and stance markers)."""
        import meshcat.geometry as mg

        vis["/Grid"].set_property("visible", False)
        vis["/Axes"].set_property("visible", False)
        vis["/Background"].set_property("top_color", [0.6, 0.76, 0.92])
        vis["/Background"].set_property("bottom_color", [0.93, 0.95, 0.97])
        two = len(self.lanes) == 2
        if self.follow:
            width = (2.9 if not two else 4.6) * self.scale
        else:
            width = self.run + 2.0 * self.scale
        d = 0.5 * width / (16 / 9 * math.tan(math.radians(FOV / 2)))
        e = (0.3 if two else 0.14 if self.follow else 0.07) * d
        vis["/Cameras/default"].set_transform(np.eye(4))
        cam = vis["/Cameras/default/rotated/<object>"]
        cam.set_property("fov", FOV)
        cam.set_property("position", [0.0, e, d])  # the "rotated" frame is three.js's y-up: z there is -y here
        vis["pinospine/base"].set_transform(_T([0.0, 0.0, -self.h]))
        vis["pinospine/base/plane"].set_object(mg.Box([400.0, 200.0, 0.02]), mg.MeshLambertMaterial(color=0xd3dac8))
        vis["pinospine/base/plane"].set_transform(_T([0.0, 95.0, -0.0105]))  # top at z = 0, far behind the lanes
        for ln in self.lanes:
            self._setup_lane(vis, ln)
        self._state: dict = {}

    def _setup_lane(self, vis, ln: _Lane) -> None:
        import meshcat.geometry as mg

        node, s = ln.node, self.scale
        length = self.strides * ln.sl + 12.0
        vis[f"{node}/ground/track"].set_object(mg.Box([length, 0.9 * s, 0.004]),
                                               mg.MeshLambertMaterial(color=LANE_COLOURS[ln.index]))
        vis[f"{node}/ground/track"].set_transform(_T([ln.x0 + 0.5 * self.strides * ln.sl, 0.0, -0.001]))
        step = ln.sl / max(1, round(ln.sl / (0.5 * s)))  # SL a whole number of steps: the loop shows no jump
        for i, x in enumerate(np.arange(ln.x0 - 6.0, ln.x0 + self.strides * ln.sl + 6.0, step)):
            vis[f"{node}/ground/stripe{i}"].set_object(mg.Box([0.04 * s, 0.9 * s, 0.004]),
                                                       mg.MeshLambertMaterial(color=0xf4f4f4 if i % 2 else 0x555555))
            vis[f"{node}/ground/stripe{i}"].set_transform(_T([x, 0.0, 0.0005]))
        ln.viz.initViewer(viewer=vis)
        ln.viz.loadViewerModel(rootNodeName=f"{node}/robot")
        vis[f"{node}/stance"].set_object(mg.Sphere(0.045 * s), mg.MeshBasicMaterial(color=COLOURS["stance"]))
        for k in range(self.strides):
            for foot, (_, x, z) in ln.plants.items():
                path = f"{node}/plants/{foot}{k}"
                vis[path].set_object(mg.Box([0.1 * s, 0.14 * s, 0.006]), mg.MeshBasicMaterial(color=COLOURS[foot]))
                vis[path].set_transform(_T([x + k * ln.sl, 0.0, max(z, 0.0) + 0.002]))
        for tr, name, kind, _, v in ln.impulses:
            if kind == "force":
                if np.hypot(*v) < 1e-3 * self.force_max:
                    continue
                geom = arrow_mesh(FORCE_ARROW * s * v / self.force_max, width=0.018 * s, y=-0.1 * s)
            else:
                if abs(v) < 1e-3 * self.torque_max:
                    continue
                geom = arc_mesh(ARC_SWEEP * v / self.torque_max, ARC_RADIUS[kind] * s, width=0.014 * s, y=-0.1 * s)
            vis[f"{node}/impulses/{tr}/{name}"].set_object(geom, mg.MeshBasicMaterial(color=COLOURS[kind]))

    # ------------------------------------------------------------------ one frame
    def lane_time(self, ln: _Lane, t: float) -> float:
        return t * ln.period / self.lanes[0].period

    def key_times(self, grid: np.ndarray) -> np.ndarray:
        """``grid`` with every phase start and transition window's start and end added (in the
        first gait's time), so that an animation switches each marker and arrow on time."""
        extra = []
        for ln in self.lanes:
            scale = self.lanes[0].period / ln.period
            marks = [s for s, _, _ in ln.tl["phases"]] + [w for pair in ln.tl["windows"].values() for w in pair]
            extra += [(k * ln.period + m) * scale for k in range(self.strides) for m in marks]
        t = np.unique(np.concatenate([grid, [x for x in extra if 0.0 <= x <= self.duration]]))
        return t[np.concatenate([[True], np.diff(t) > 1e-9])]

    def draw(self, vis, t: float, animated: bool = False, final: bool = False) -> None:
        """Place everything at time ``t`` (s of the first gait, in [0, duration]) into ``vis``:
        a meshcat visualizer, or one frame of a meshcat ``Animation`` (``animated``). Only what
        changed since the last frame is sent, except at the ``final`` frame of an animation,
        where every animated node is keyed (every clip then lasts the whole animation)."""
        state = self._state
        visible = []

        def show(path, on, where=None):
            if where is not None and (on or final):
                vis[path].set_transform(_T(where))
            if final or state.get(path) != on:
                state[path] = on
                visible.append((path, on))

        for ln in self.lanes:
            tl = self.lane_time(ln, t)
            q = ln.q_at(tl)
            ln.viz.viewer = vis
            ln.viz.display(ln.model.cmap.to_pin(q))
            shift = -(ln.x0 + ln.speed * tl) if self.follow else -(ln.x0 + 0.5 * self.run)
            vis[ln.node].set_transform(_T([shift, ln.y, -self.h]))
            k = min(math.floor(tl / ln.period + 1e-12), self.strides - 1)
            local = tl - k * ln.period
            points = ln.model.points(q)
            foot = STANCE_FOOT.get(ln.phase_at(local))
            show(f"{ln.node}/stance", foot is not None, points[f"foot_{foot or 'front'}"] @ _XZ)
            for kk in range(self.strides):
                for f, (ts, _, _) in ln.plants.items():
                    show(f"{ln.node}/plants/{f}{kk}", tl >= kk * ln.period + ts - 1e-9)
            for tr, name, _, point, _ in ln.impulses:
                w0, w1 = ln.tl["windows"][tr]
                on = w0 - 1e-9 <= local < w1
                show(f"{ln.node}/impulses/{tr}/{name}", on, points[point] @ _XZ)
        for path, on in visible:
            if animated:
                vis[path].set_property("visible", "boolean", on)
            else:
                vis[path].set_property("visible", on)

    # ------------------------------------------------------------------ the page
    def info(self, slow: float = 1.0, live: bool = False) -> dict:
        """What the page's text overlay needs (its timelines, titles, scales)."""
        return {"live": live, "slow": slow, "strides": self.strides, "duration": self.duration,
                "lanes": [{"title": ln.title(), "period": ln.period, "segments": ln.tl["segments"],
                           "where": ("near lane" if ln.index == 0 else "far lane") if len(self.lanes) == 2 else "",
                           "colour": f"#{LANE_COLOURS[ln.index]:06x}"} for ln in self.lanes],
                "legend": (f"ground impulse arrow {FORCE_ARROW * self.scale:.2g} m = {self.force_max:.3g} N·s; "
                           "joint / ankle "
                           f"impulse arc {math.degrees(ARC_SWEEP):.0f}° = {self.torque_max:.3g} N·m·s "
                           "(counter-clockwise positive); yellow: stance foot; blue / red plates: front / rear "
                           "foot plants")}


def record(scene: Scene, fps: float = 60.0, slow: float = 1.0, repetitions: int = 1000) -> list[bytes]:
    """The meshcat commands that draw ``scene`` and animate it over its duration (keys at
    ``fps`` per second of the stride, played ``slow`` times slower, ``repetitions`` times)."""
    import meshcat
    from meshcat.animation import Animation

    rec = _Recorder()
    vis = meshcat.Visualizer(window=rec)
    scene.setup(vis)
    n = max(2, round(scene.duration * fps))
    anim = Animation(default_framerate=n / scene.duration / slow)
    times = scene.key_times(np.linspace(0.0, scene.duration, n + 1))
    for i, t in enumerate(times):  # keys at fractional frames too: every window switches on time
        with anim.at_frame(vis, t * n / scene.duration) as frame:
            scene.draw(frame, float(t), animated=True, final=i in (0, len(times) - 1))
    vis.set_animation(anim, play=True, repetitions=repetitions)
    return rec.commands


def gait_page(gait, path: str | Path | None = None, fps: float = 60.0, strides: int = 3, follow: bool = True,
              repetitions: int = 1000, viewer_script: str | None = None, compare=None, slow: float = 1.0) -> str:
    """The static HTML page that plays ``gait`` (GaitResult, JSON document or path; a stored
    gait without trajectories is re-evaluated), with ``compare`` (another gait) beside it.

    Returns the HTML text; writes it to ``path`` when given. ``slow``: play that many times
    slower than real time. ``viewer_script``: None (default) inlines meshcat's viewer script,
    so the page stands alone; a relative path (URL) makes the page load it from there instead
    (written once with :func:`write_viewer_script`), so that many pages share one copy.
    """
    docs = [playable(gait)] + ([] if compare is None else [playable(compare)])
    if not (math.isfinite(slow) and slow > 0):
        raise PinospineError(f"slow must be a positive finite number, got {slow!r}")
    scene = Scene(docs, strides=strides, follow=follow)
    commands = record(scene, fps=fps, slow=slow, repetitions=repetitions)
    html = page(scene.info(slow=slow), commands=commands, viewer_script=viewer_script)
    if path is not None:
        Path(path).write_text(html, encoding="utf-8")
    return html


def _viewer_source() -> Path:
    import meshcat

    return Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"


def write_viewer_script(folder: str | Path) -> Path:
    """Write meshcat's viewer script into ``folder`` (once: an identical copy is kept) and
    return its path, for pages made with ``gait_page(..., viewer_script=...)``."""
    src = _viewer_source()
    dest = Path(folder) / "meshcat.min.js"
    if not (dest.is_file() and dest.stat().st_size == src.stat().st_size):
        dest.parent.mkdir(parents=True, exist_ok=True)
        dest.write_bytes(src.read_bytes())
    return dest


_OVERLAY_JS = """
(function () {
  var info = PINOSPINE;
  function label(lane, t) {
    var s = lane.segments;
    for (var i = 0; i < s.length; i++) { if (t >= s[i][0] - 1e-9 && t < s[i][1] - 1e-9) { return s[i][2]; } }
    return s[s.length - 1][2];
  }
  function show(t) {  // t: seconds of the first gait since the first apex
    var T0 = info.lanes[0].period;
    var n = Math.min(Math.floor(t / T0 + 1e-9), info.strides - 1);
    var phi = Math.min(Math.max(t / T0 - n, 0), 1);
    info.lanes.forEach(function (lane, i) {
      var tl = phi * lane.period;
      document.getElementById("pinospine-phase" + i).textContent = label(lane, tl);
      document.getElementById("pinospine-time" + i).textContent = tl.toFixed(3);
      document.getElementById("pinospine-stride" + i).textContent = String(n + 1);
    });
    window.pinospineTime = t;
  }
  window.pinospineShow = show;
  if (!info.live) {
    var tick = function () {
      var a = viewer.animator;
      show(((a && a.time) || 0) / info.slow);
      requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
  } else {
    var status = document.getElementById("pinospine-status");
    var ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws");
    ws.binaryType = "arraybuffer";
    ws.onopen = function () { status.textContent = "live"; };
    ws.onmessage = function (m) {
      if (typeof m.data === "string") { var s = JSON.parse(m.data); if (s.t !== undefined) { show(s.t); } }
      else {  // one frame: each command's length (4 bytes, big-endian), then the command
        var bytes = new Uint8Array(m.data), view = new DataView(m.data), i = 0;
        while (i + 4 <= bytes.length) {
          var n = view.getUint32(i);
          viewer.handle_command_bytearray(bytes.subarray(i + 4, i + 4 + n));
          i += 4 + n;
        }
      }
    };
    ws.onclose = function () { status.textContent = "disconnected: the playback server stopped"; };
  }
})();
"""


def page(info: dict, commands: list[bytes] | None = None, viewer_script: str | None = None) -> str:
    """The HTML page: meshcat's viewer, the text overlay and either the recorded ``commands``
    (a static page) or, with ``info["live"]``, a websocket client of the live server."""
    esc = _html_text.escape
    if viewer_script is None:
        viewer = f"<script>\n{_viewer_source().read_text()}\n</script>"
    else:
        viewer = f'<script src="{esc(Path(viewer_script).as_posix(), quote=True)}"></script>'
    calls = "\n".join(
        "viewer.handle_command_bytearray(Uint8Array.from(atob(\"{}\"), c => c.charCodeAt(0)));".format(
            base64.b64encode(c).decode("ascii")) for c in commands or [])
    slow = info["slow"]
    lanes = "".join(
        f'<div class="lane"><span class="swatch" style="background:{lane["colour"]}"></span>'
        f'{esc(lane["where"] + ": " if lane["where"] else "")}<b>{esc(lane["title"])}</b><br>'
        f'phase <span class="phase" id="pinospine-phase{i}">{esc(lane["segments"][0][2])}</span>'
        f' · stride time <span id="pinospine-time{i}">0.000</span> / {lane["period"]:.3f} s'
        f' · stride <span id="pinospine-stride{i}">1</span> of {info["strides"]}</div>'
        for i, lane in enumerate(info["lanes"]))
    speed = "real time" if slow == 1 else f"{slow:g}× slower than real time"
    if len(info["lanes"]) == 2:
        speed += ", aligned by stride fraction"
    status = ' · <span id="pinospine-status">connecting…</span>' if info["live"] else ""
    title = " vs ".join(lane["title"] for lane in info["lanes"])
    data = json.dumps(info).replace("</", "<\\/")
    return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>pinospine: {esc(title)}</title><link rel="icon" href="data:,">
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#pinospine-overlay {{ position: absolute; left: 10px; top: 10px; max-width: 62vw; padding: 8px 12px;
  background: rgba(255, 255, 255, 0.82); border-radius: 6px; color: #111; pointer-events: none;
  font: 14px/1.45 system-ui, -apple-system, "Segoe UI", sans-serif; }}
#pinospine-overlay .lane {{ margin-bottom: 4px; }}
#pinospine-overlay .phase {{ display: inline-block; min-width: 2.6em; font-size: 20px; font-weight: bold; }}
#pinospine-overlay .swatch {{ display: inline-block; width: 0.9em; height: 0.9em; margin-right: 6px;
  border: 1px solid #555; vertical-align: -1px; }}
#pinospine-overlay .legend {{ font-size: 12px; color: #333; }}</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="pinospine-overlay">{lanes}<div class="legend">{esc(speed)}{status}<br>{esc(info["legend"])}</div></div>
{viewer}
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
window.viewer = viewer;
var PINOSPINE = {data};
{calls}
{_OVERLAY_JS}
</script>
</body>
</html>
"""
