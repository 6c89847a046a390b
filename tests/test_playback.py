"""Static meshcat playback: the page carries the viewer, the model and an animation whose
keyframes are the gait's own configurations."""

from __future__ import annotations

import base64
import json
import re

import numpy as np
import pinocchio as pin
import umsgpack

import pinospine as ps
from pinospine.playback import gait_page, stride_frames


def test_page_animates_the_gait(tmp_path):
    m = ps.load_model("rigid")
    g = ps.evaluate_gait(m, 7.5, 1.5, ps.default_seed(m, 7.5, 1.5), table=False)
    html = gait_page(json.loads(g.to_json()), tmp_path / "p.html", fps=30, strides=1, follow=False)
    assert (tmp_path / "p.html").read_text() == html
    assert "MeshCat.Viewer" in html and len(html) > 500_000  # the viewer script is inlined
    cmds = [umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'atob\("([^"]+)"\)', html)]
    kinds = [c["type"] for c in cmds]
    assert kinds.count("set_object") >= 5 and kinds[-1] == "set_animation"
    anim = cmds[-1]["animations"]
    times, frames = stride_frames(g.to_dict(), 30, 1)
    torso = next(a for a in anim if a["path"].endswith("robot/torso_0"))
    track = next(t for t in torso["clip"]["tracks"] if t["name"] == ".position")
    assert len(track["keys"]) == len(times)
    # keyframe k of the torso sits where forward kinematics puts the torso at frame k
    data = m.pin_model.createData()
    for k in (0, len(times) // 2, len(times) - 1):
        pin.forwardKinematics(m.pin_model, data, m.cmap.to_pin(frames[k]))
        np.testing.assert_allclose(track["keys"][k]["value"], data.oMi[m.root_joint].translation, atol=1e-9)
    assert abs(times[-1] - 1.0 / 1.5) < 1.0 / 30 + 1e-12
