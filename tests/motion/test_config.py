"""Motion configs: shipped ones load, bad input is one line.

Motion configs: the shipped ones load (and equal their embedded copies); bad input gives one
line naming the file, the key path and what is valid.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from nlpik.cli.animate import BUNDLED, bundled_motion
from nlpik.errors import ConfigError
from nlpik.motion.config import load_motion_config

ROOT = Path(__file__).resolve().parents[2]

KEYED = """
[motion]
duration = 2.0
fps = 10
[figure]
name = "humanoid"
[[keyframes]]
time = 0.0
pose = "rest"
[[keyframes]]
time = 1.0
joints = { right_elbow = -60, right_shoulder = [0, -30, 0] }
"""

IK = """
[motion]
duration = 1.0
fps = 10
[figure]
name = "chain-7"
[ik]
solver = "dls"
[[ik.goals]]
kind = "position"
site = "tip"
path = { kind = "catmull-rom", points = [[1, 0, 0], [0.8, 0.3, 0.1], [0.6, 0.5, 0.2]] }
"""


def load(tmp_path, text, name="m.toml"):
    p = tmp_path / name
    p.write_text(text)
    return load_motion_config(p)


@pytest.mark.parametrize("name", BUNDLED)
def test_shipped_configs_load_and_match_their_embedded_copies(name):
    path = ROOT / "configs" / f"motion_{name}.toml"
    assert path.read_text() == bundled_motion(name).read_text()
    cfg = load_motion_config(path)
    assert cfg.duration > 0 and cfg.fps > 0


def test_a_keyframed_and_an_ik_config(tmp_path):
    k = load(tmp_path, KEYED)
    assert k.mode == "keyframes" and len(k.keyframes.times) == 2
    assert k.keyframes.poses[1, k.figure.dof_index["right_elbow"]] == pytest.approx(np.radians(-60))
    i = load(tmp_path, IK)
    assert (
        i.mode == "ik" and i.ik.solver == "dls" and i.ik.tracks[0].motion.path.kind == "catmull-rom"
    )


BAD = [
    # (edit of the text, expected pieces of the message)
    (
        KEYED + '[velocity]\nkind = "keys"\nkeys = [[0.2, 0.5], [0.6, 0.3]]\n',
        ["velocity.keys[1]", "decreases", "must not decrease"],
    ),
    (
        IK.replace("[0.8, 0.3, 0.1], [0.6, 0.5, 0.2]", "[1, 0, 0], [1, 0, 0]"),
        ["ik.goals[0].path", "zero-length path"],
    ),
    (KEYED.replace("time = 1.0", "time = 0.0"), ["keyframes[1].time", "repeats keyframes[0].time"]),
    (
        KEYED.replace('pose = "rest"', "values = [0, 0, 0]"),
        ["keyframes[0].values", "has 3 numbers", "has 50 joint coordinates"],
    ),
    (
        KEYED.replace("right_elbow = -60", "right_elbw = -60"),
        ["keyframes[1].joints.right_elbw", "did you mean 'right_elbow'", "valid joints"],
    ),
    (KEYED.replace("duration = 2.0", "duration = -2.0"), ["motion.duration", "must be > 0"]),
    (KEYED.replace("fps = 10", "fps = -5"), ["motion.fps", "must be > 0"]),
    (
        KEYED.replace("fps = 10", "fsp = 10"),
        ["motion.fsp", "unknown key (did you mean 'fps'?)", "valid keys"],
    ),
    (
        KEYED + '[inbetween]\nrotation = "lerp"\n',
        ["inbetween.rotation", "must be one of 'squad', 'slerp'"],
    ),
    (KEYED.replace("time = 1.0", "time = 3.0"), ["keyframes[1].time", "after the clip's end"]),
    (
        KEYED + '[root]\npath = { kind = "linear", points = [[0, 0, 0], [1, 0, 0]] }\n',
        ["root.path", "no root translation coordinates", "BVH figures", 'root = "floating"'],
    ),
    (IK.replace('solver = "dls"', 'solver = "dsl"'), ["ik.solver", "unknown solver 'dsl'"]),
    (
        IK.replace('site = "tip"', 'site = "tpi"'),
        ["ik.goals[0].site", "no site 'tpi'", "valid sites"],
    ),
    (
        IK.replace('kind = "catmull-rom"', 'kind = "spline"'),
        ["ik.goals[0].path.kind", "must be one of"],
    ),
    (IK + '[[keyframes]]\ntime = 0\npose = "rest"\n', ["either [[keyframes]]", "or [ik]"]),
]


@pytest.mark.parametrize("text,pieces", BAD, ids=[p[0] for _, p in BAD])
def test_bad_configs_are_one_line_errors_naming_file_and_key(tmp_path, text, pieces):
    with pytest.raises(ConfigError) as e:
        load(tmp_path, text, "bad.toml")
    msg = str(e.value)
    assert msg.startswith(str(tmp_path / "bad.toml")) and "\n" not in msg, msg
    for piece in pieces:
        assert piece in msg, msg


def test_a_root_path_drives_a_bvh_figure(tmp_path):
    from nlpik.figure.io import sample_path
    from nlpik.motion.animate import animate
    from nlpik.motion.root_motion import root_position

    text = f"""
[motion]
duration = 1.0
fps = 20
[figure]
file = "{sample_path("walk.bvh")}"
[[keyframes]]
time = 0.0
joints = {{ LeftArm = [0, 0, -30] }}
[root]
origin = "start"
follow = true
path = {{ kind = "catmull-rom", points = [[0, 0, 0], [0.5, 0, 0.5], [1.0, 0, 0]] }}
"""
    cfg = load(tmp_path, text)
    clip = animate(cfg)
    joint = cfg.figure.joint(cfg.root.joint)
    sl = cfg.figure.dof_slice(joint.name)
    start = root_position(joint, cfg.keyframes.poses[0][sl])
    got = root_position(joint, clip.frames[:, sl])
    assert np.allclose(got, start + cfg.root.motion.position(clip.times), atol=1e-12)
    # follow: the hips turn with the path; for this path in the x-z plane (the BVH's y is up) the
    # turn since t = 0 is a rotation about y by the change of the tangent's heading atan2(tx, tz)
    from nlpik.kinematics import kinematics

    _, R = kinematics(cfg.figure).links(clip.frames)
    Rh = R[:, cfg.figure.joint_index["Hips"]]
    tangent = cfg.root.motion.tangent(clip.times)
    heading = np.arctan2(tangent[:, 0], tangent[:, 2])
    for k in range(clip.n_frames):
        a = heading[k] - heading[0]
        Ry = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
        assert np.allclose(Rh[k] @ Rh[0].T, Ry, atol=1e-6)
    assert np.ptp(heading) > 1.0
