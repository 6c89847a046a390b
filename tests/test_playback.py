"""Static meshcat playback: the page carries the viewer, the model and an animation whose
keyframes are the gait's own configurations; it stands alone (nothing loaded from anywhere),
labels the phases and transitions, marks the stance foot and draws the transition impulses
as arrows scaled by magnitude; two gaits play side by side, aligned by stride fraction."""

from __future__ import annotations

import base64
import json
import re

import numpy as np
import pinocchio as pin
import pytest
import umsgpack

import pinospine as ps
from pinospine.cycle import PHASE_LABELS, TRANSITION_LABELS
from pinospine.playback import ARC_SWEEP, FORCE_ARROW, Scene, gait_page, playable, stride_frames, timeline


@pytest.fixture(scope="module")
def rigid():
    m = ps.load_model("rigid")
    return json.loads(ps.evaluate_gait(m, 7.5, 1.5, ps.default_seed(m, 7.5, 1.5), table=False).to_json())


@pytest.fixture(scope="module")
def articulated():
    m = ps.load_model("articulated")
    g = ps.evaluate_gait(m, 7.5, 3.0, ps.default_seed(m, 7.5, 3.0), table=False, samples_per_step=1)
    return json.loads(g.to_json())


def commands(html: str) -> list[dict]:
    return [umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'atob\("([^"]+)"\)', html)]


def overlay(html: str) -> dict:
    return json.loads(re.search(r"var PINOSPINE = (\{.*?\});\n", html).group(1))


def clips(cmds: list[dict]) -> dict:
    return {a["path"]: a["clip"] for a in cmds[-1]["animations"]}


def track(clip: dict, name: str) -> list[dict]:
    return next(t for t in clip["tracks"] if t["name"] == name)["keys"]


def test_page_animates_the_gait(tmp_path, rigid):
    m = ps.load_model("rigid")
    html = gait_page(rigid, tmp_path / "p.html", fps=30, strides=1, follow=False)
    assert (tmp_path / "p.html").read_text(encoding="utf-8") == html
    assert "MeshCat.Viewer" in html and len(html) > 500_000  # the viewer script is inlined
    cmds = commands(html)
    kinds = [c["type"] for c in cmds]
    assert kinds.count("set_object") >= 5 and kinds[-1] == "set_animation"
    torso = clips(cmds)["/meshcat/pinospine/lane0/robot/visuals/torso_0"]  # drawn by Pinocchio's MeshcatVisualizer
    keys = track(torso, ".position")
    period = 1.0 / 1.5
    assert len(keys) >= round(period * 30) + 1
    # keyframe k of the torso sits where forward kinematics puts the torso at that time
    data = m.pin_model.createData()
    times, frames = stride_frames(rigid, 30, 1)
    for k in (0, len(times) // 2, len(times) - 1):
        key = min(keys, key=lambda x: abs(x["time"] / torso["fps"] - times[k]))
        assert abs(key["time"] / torso["fps"] - times[k]) < 1e-9
        pin.forwardKinematics(m.pin_model, data, m.cmap.to_pin(frames[k]))
        np.testing.assert_allclose(key["value"], data.oMi[m.root_joint].translation, atol=1e-9)
    assert abs(keys[-1]["time"] / torso["fps"] - period) < 1e-9
    assert all(abs(track(c, ".visible")[-1]["time"] / c["fps"] - period) < 1e-9  # every clip lasts the stride
               for c in clips(cmds).values() if any(t["name"] == ".visible" for t in c["tracks"]))


def test_page_stands_alone(tmp_path, rigid):
    html = gait_page(rigid, fps=20, strides=1)
    assert not re.search(r"""(?:src|href)\s*=\s*["']?\s*(?:https?:)?//""", html, re.I)  # no http(s) src or href
    assert not re.search(r"<link[^>]+stylesheet|@import|url\(\s*['\"]?https?:", html, re.I)
    assert '<link rel="icon" href="data:,">' in html  # not even the browser's favicon request
    assert html.count("<script src") == 0


def test_phase_and_transition_labels(rigid):
    tl = timeline(rigid)
    segs = tl["segments"]
    assert segs[0][0] == 0.0 and abs(segs[-1][1] - tl["period"]) < 1e-12
    assert all(abs(a[1] - b[0]) < 1e-12 and a[0] < a[1] for a, b in zip(segs, segs[1:], strict=False))  # tiles [0, T)
    labels = [s[2] for s in segs]
    assert labels == ["1a1b", "1b", "1b2", "2", "23", "3", "34", "4", "41a", "1a"]
    for tr, (w0, w1) in tl["windows"].items():  # a transition's window starts at it, within its gap
        assert [s for s in segs if s[2] == tr] == [[w0, w1, tr]]
    html = gait_page(rigid, fps=20, strides=2, slow=4)
    info = overlay(html)
    assert info["slow"] == 4 and info["strides"] == 2 and not info["live"]
    assert [s[2] for s in info["lanes"][0]["segments"]] == labels
    title = info["lanes"][0]["title"]
    assert title.startswith("rigid · 7.5 m/s · 1.5 strides/s · CoT ") and f"{rigid['cost_of_transport']:.3f}" in title
    for i in ("phase", "time", "stride"):
        assert f'id="pinospine-{i}0"' in html  # the text over the scene
    assert "4× slower than real time" in html
    assert set(PHASE_LABELS) | set(TRANSITION_LABELS) == set(labels)


def test_stance_marker_and_impulse_arrows(rigid):
    html = gait_page(rigid, fps=30, strides=1)
    cmds = commands(html)
    objects = {c["path"]: c for c in cmds if c["type"] == "set_object"}
    node = "/meshcat/pinospine/lane0"
    for tr in rigid["transitions"]:
        imp = tr["impulses"]
        names = {f"{node}/impulses/{tr['label']}/{j}" for j, v in imp["joints"].items() if abs(v) > 1e-2}
        if imp["force"] is not None:
            names |= {f"{node}/impulses/{tr['label']}/ground", f"{node}/impulses/{tr['label']}/ankle"}
        assert names <= set(objects), tr["label"]
    info, tl, anim = overlay(html), timeline(rigid), clips(cmds)
    period = tl["period"]
    # the ground impulse's arrow: as long as FORCE_ARROW times its share of the largest one, along it
    forces = {t["label"]: np.asarray(t["impulses"]["force"]) for t in rigid["transitions"] if t["impulses"]["force"]}
    fmax = max(np.hypot(*f) for f in forces.values())
    assert f"{fmax:.3g} N·s" in info["legend"]
    for tr, f in forces.items():
        geo = objects[f"{node}/impulses/{tr}/ground"]["object"]["geometries"][0]
        v = np.frombuffer(geo["data"]["attributes"]["position"]["array"].data, dtype=np.float32).reshape(-1, 3)
        tip = v[np.argmax(v @ [f[0], 0.0, f[1]])]
        np.testing.assert_allclose(np.hypot(tip[0], tip[2]), FORCE_ARROW * np.hypot(*f) / fmax, rtol=1e-5)
        # shown from the transition to the end of its window only
        vis = track(anim[f"{node}/impulses/{tr}/ground"], ".visible")
        w0, w1 = tl["windows"][tr]
        fps = anim[f"{node}/impulses/{tr}/ground"]["fps"]
        for t in np.linspace(0.0, period, 97)[:-1]:
            on = [k["value"] for k in vis if k["time"] / fps <= t + 1e-12][-1]
            assert on == (w0 - 1e-9 <= t < w1 - 1e-9), (tr, t)
    assert 0 < ARC_SWEEP < 2 * np.pi
    # the stance marker: visible exactly in the stance phases, at the stance foot
    stance = anim[f"{node}/stance"]
    vis = track(stance, ".visible")
    for s, e, lab in tl["phases"]:
        for t in np.linspace(s, e, 5)[1:-1]:
            assert [k["value"] for k in vis if k["time"] / stance["fps"] <= t][-1] == (lab in ("2", "4")), lab
    # the foot plants: one per foot and stride, on the ground
    plants = [p for p in objects if "/plants/" in p]
    assert sorted(p.rsplit("/", 1)[1] for p in plants) == ["front0", "rear0"]


def test_compare_side_by_side_aligned_by_stride_fraction(rigid, articulated):
    html = gait_page(rigid, compare=articulated, fps=30, strides=2)
    info, cmds = overlay(html), commands(html)
    a, b = info["lanes"]
    assert a["title"].startswith("rigid · 7.5 m/s · 1.5 strides/s")
    assert b["title"].startswith("articulated · 7.5 m/s · 3 strides/s")
    assert (a["where"], b["where"]) == ("near lane", "far lane")
    assert abs(b["period"] - 1 / 3.0) < 1e-9
    anim = clips(cmds)
    ra = anim["/meshcat/pinospine/lane0/robot/visuals/torso_0"]
    rb = anim["/meshcat/pinospine/lane1/robot/visuals/rear_torso_0"]
    # both last the same time (two of the first gait's strides), the second running at its stride fraction
    assert abs(track(ra, ".position")[-1]["time"] - track(rb, ".position")[-1]["time"]) < 1e-9
    scene = Scene([playable(rigid), playable(articulated)], strides=2)
    assert abs(scene.lane_time(scene.lanes[1], scene.duration) - 2 / 3.0) < 1e-12
    lanes = {c["path"] for c in cmds if c["type"] == "set_object" and "/impulses/" in c["path"]}
    assert any("/lane0/" in p for p in lanes) and any("/lane1/" in p for p in lanes)


def test_stored_gait_without_trajectories_is_reevaluated(rigid):
    bare = json.loads(json.dumps(rigid))
    for p in bare["phases"]:
        p.pop("trajectory")
    doc = playable(bare)
    assert all(p.get("trajectory") for p in doc["phases"])
    np.testing.assert_allclose(doc["phases"][2]["q1"], rigid["phases"][2]["q1"], atol=1e-6)
    incomplete = json.loads(json.dumps(rigid))
    incomplete.update(complete=False, phases=incomplete["phases"][:2], transitions=incomplete["transitions"][:1],
                      total_work=None, cost_of_transport=None, selection_objective=None)
    with pytest.raises(ps.PinospineError, match="incomplete"):
        playable(incomplete)


def test_a_smaller_robot_is_framed_and_drawn_to_its_size(rigid):
    m = ps.load_model("solo12")  # a derived model: legs of about half the dissertation's
    g = json.loads(ps.evaluate_gait(m, 5.5, 2.0, ps.default_seed(m, 5.5, 2.0), table=False,
                                    samples_per_step=1).to_json())
    p = m.points(np.zeros(m.n))
    leg = float(np.hypot(*(p["hip_rear"] - p["foot_rear"])))
    small, large = Scene([playable(g)]), Scene([playable(rigid)])
    assert large.scale == pytest.approx(1.0) and small.scale == pytest.approx(leg / 0.6) and small.scale < 0.8
    assert f"ground impulse arrow {FORCE_ARROW * small.scale:.2g} m" in small.info()["legend"]
