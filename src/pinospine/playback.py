"""Browser playback of a gait with meshcat: a self-contained static HTML page.

:func:`gait_page` records the meshcat commands that draw the model (the URDF's visual boxes
and cylinders) and animate it through the stride, and inlines them with meshcat's viewer
script into one HTML file that plays in any browser with no server running (the page is
rebuilt from the gait JSON alone, so it can be re-made from stored results). ``follow=True``
(default) shows the body on a treadmill: the scene moves back at the mean speed and the
ground stripes stream past.
"""

from __future__ import annotations

import base64
from pathlib import Path

import numpy as np
import pinocchio as pin

from .documents import gait_document
from .models import load_model

_ROT_Y_TO_Z = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # meshcat cylinders run along y


class _Recorder:
    """A meshcat "window" that keeps every command instead of sending it to a server."""

    def __init__(self):
        self.commands: list[bytes] = []

    def send(self, command) -> None:
        import umsgpack

        self.commands.append(umsgpack.packb(command.lower()))


def stride_frames(doc: dict, fps: float = 60.0, strides: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and thesis configurations resampled at ``fps`` over ``strides`` strides."""
    ts, qs = [], []
    t0 = 0.0
    for p in doc["phases"]:
        tr = p.get("trajectory")
        if tr is None:
            raise ValueError("the gait has no trajectories (save it with trajectories=True)")
        ts.append(t0 + np.asarray(tr["t"]))
        qs.append(np.asarray(tr["q"]))
        t0 += p["duration"]
    t = np.concatenate(ts)
    q = np.concatenate(qs)
    t, idx = np.unique(t, return_index=True)  # phase ends meet phase starts
    q = q[idx]
    period, sl = t0, doc["stride_length"]
    times = np.arange(0.0, strides * period, 1.0 / fps)
    local = np.mod(times, period)
    k = np.floor(times / period + 1e-12)
    frames = np.column_stack([np.interp(local, t, q[:, j]) for j in range(q.shape[1])])
    frames[:, 0] += k * sl
    return times, frames


def gait_page(gait, path: str | Path | None = None, fps: float = 60.0, strides: int = 3, follow: bool = True,
              repetitions: int = 1000, viewer_script: str | None = None) -> str:
    """The static HTML page that plays ``gait`` (GaitResult, JSON document or path).

    Returns the HTML text; writes it to ``path`` when given. ``viewer_script``: None (default)
    inlines meshcat's viewer script, so the page stands alone; a relative path (URL) makes the
    page load it from there instead (written once with :func:`write_viewer_script`), so that
    many pages share one copy.
    """
    import meshcat
    import meshcat.geometry as mg
    from meshcat.animation import Animation

    doc = gait_document(gait)
    m = load_model(doc["model"])
    if m.visual_model is None:
        raise ValueError(f"model {doc['model']!r} has no visual geometry")
    rec = _Recorder()
    vis = meshcat.Visualizer(window=rec)
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    # side view: the camera rig sits at hip height and the camera 2.6 m to the model's right
    # (meshcat's "rotated" camera frame is three.js's y-up frame: z there is -y here)
    cam = np.eye(4)
    cam[:3, 3] = [0.3, 0.0, 0.35]
    vis["/Cameras/default"].set_transform(cam)
    vis["/Cameras/default/rotated/<object>"].set_property("position", [0.0, 0.25, 2.6])
    geoms = []
    for go in m.visual_model.geometryObjects:
        shape = go.geometry
        colour = int(round(go.meshColor[0] * 255)) << 16 | int(round(go.meshColor[1] * 255)) << 8 | int(
            round(go.meshColor[2] * 255))
        material = mg.MeshLambertMaterial(color=colour)
        name = f"robot/{go.name}"
        if type(shape).__name__ == "Box":
            vis[name].set_object(mg.Box(list(2.0 * np.asarray(shape.halfSide))), material)
            extra = np.eye(3)
        elif type(shape).__name__ == "Cylinder":
            vis[name].set_object(mg.Cylinder(2.0 * shape.halfLength, shape.radius), material)
            extra = _ROT_Y_TO_Z
        else:
            continue
        geoms.append((name, go.parentJoint, go.placement, extra))
    times, frames = stride_frames(doc, fps, strides)
    speed = doc["speed"]
    span = strides * doc["stride_length"] + 4.0
    stripes = np.arange(-2.0, span, 0.5)
    for i in range(len(stripes)):
        vis[f"ground/stripe{i}"].set_object(mg.Box([0.05, 0.6, 0.005]), mg.MeshLambertMaterial(
            color=0x444444 if i % 2 else 0x999999))
    vis["ground/plane"].set_object(mg.Box([span + 4.0, 0.6, 0.002]), mg.MeshLambertMaterial(color=0xdddddd))
    anim = Animation(default_framerate=fps)
    data = m.pin_model.createData()
    for i, (t, q) in enumerate(zip(times, frames, strict=True)):
        shift = -speed * t if follow else 0.0
        pin.forwardKinematics(m.pin_model, data, m.cmap.to_pin(q))
        with anim.at_frame(vis, i) as frame:
            for name, joint, placement, extra in geoms:
                oM = data.oMi[joint] * placement
                T = np.eye(4)
                T[:3, :3] = oM.rotation @ extra
                T[:3, 3] = oM.translation + [shift, 0.0, 0.0]
                frame[name].set_transform(T)
            for j, x in enumerate(stripes):
                T = np.eye(4)
                T[:3, 3] = [x + shift, 0.0, 0.001]
                frame[f"ground/stripe{j}"].set_transform(T)
            T = np.eye(4)
            T[:3, 3] = [span / 2 - 2.0 + shift, 0.0, -0.001]
            frame["ground/plane"].set_transform(T)
    vis.set_animation(anim, play=True, repetitions=repetitions)
    html = _html(rec.commands, f"pinospine: {doc['model']} {doc['speed']:g} m/s, {doc['stride_frequency']:g}/s",
                 viewer_script)
    if path is not None:
        Path(path).write_text(html)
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


def _html(commands: list[bytes], title: str, viewer_script: str | None = None) -> str:
    if viewer_script is None:
        viewer = f"<script>\n{_viewer_source().read_text()}\n</script>"
    else:
        viewer = f'<script src="{Path(viewer_script).as_posix().replace(chr(34), "%22")}"></script>'
    calls = "\n".join(
        "viewer.handle_command_bytearray(Uint8Array.from(atob(\"{}\"), c => c.charCodeAt(0)));".format(
            base64.b64encode(c).decode("ascii")) for c in commands)
    return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}</style></head>
<body>
<div id="meshcat-pane"></div>
{viewer}
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
window.viewer = viewer;
{calls}
</script>
</body>
</html>
"""
