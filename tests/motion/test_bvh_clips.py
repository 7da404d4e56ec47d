"""The shipped motion configs and a UR5 IK clip, through ``nlpik animate --bvh``: bvhio reads
every joint, the frame count and the frame time, and the file's joint frames equal nlpik's FK of
the frames table within 1e-9 (the double-precision reading of :mod:`bvh_reference`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from bvh_reference import bvhio_positions, float64_frames

from nlpik.cli import main
from nlpik.cli.animate import motion_config_path
from nlpik.kinematics import kinematics
from nlpik.motion.config import load_motion_config

UR5_CIRCLE = """
[motion]
name = "ur5_circle"
duration = 2.0
fps = 5

[figure]
file = "{urdf}"

[ik]
solver = "auto"
warm = true
start = {{ shoulder_lift_joint = -60, elbow_joint = 60 }}

[[ik.goals]]
kind = "position"
site = "tool0"
origin = "start"
path = {{ kind = "catmull-rom", closed = true, points = [
    [0.0, 0.0, 0.0], [0.0, 0.1, 0.1], [0.0, 0.0, 0.2], [0.0, -0.1, 0.1] ] }}
"""


def _check(tmp_path, config_path, overrides=()):
    bvh, table = tmp_path / "clip.bvh", tmp_path / "clip.parquet"
    args = ["animate", str(config_path), "--no-video", "--quiet", "--bvh", str(bvh)]
    rc = main([*args, "--frames", str(table), *(a for o in overrides for a in ("--set", o))])
    assert rc in (0, 1)  # 1: some IK frame missed its goals; the clip is still written
    config = load_motion_config(config_path, overrides)
    fig = config.figure
    rows = pd.read_parquet(table)
    Q = rows[list(fig.dof_names)].to_numpy()
    header, frames = float64_frames(bvh)
    assert header["frames"] == len(Q)
    P, R = kinematics(fig).links(Q)
    worst = 0.0
    for j in fig.joints:
        if j.name in frames:
            Rb, pb = frames[j.name]
            k = fig.joint_index[j.name]
            worst = max(worst, np.max(np.abs(pb * 0.01 - P[:, k])), np.max(np.abs(Rb - R[:, k])))
        else:
            assert j.name.endswith("_position"), f"{j.name} is not in the BVH file"
    assert worst < 1e-9
    bv, positions = bvhio_positions(bvh)
    assert bv["frames"] == len(Q) and bv["frame_time"] == pytest.approx(1 / config.fps, rel=1e-15)
    assert set(positions) == {n for n in frames if "/" not in n}
    for name, p in positions.items():
        assert np.max(np.abs(p - frames[name][1])) < 1e-4, name


@pytest.mark.parametrize("name", ["keyframes", "reach", "snake"])
def test_the_shipped_motion_configs_give_bvh_that_bvhio_reads_at_their_frames(tmp_path, name):
    _check(tmp_path, motion_config_path(name), ["motion.fps=5"])


def test_a_ur5_ik_clip_gives_bvh_that_bvhio_reads_at_its_frames(tmp_path):
    from robot_models import robot_urdf

    path = tmp_path / "ur5_circle.toml"
    path.write_text(UR5_CIRCLE.format(urdf=robot_urdf("ur_description/urdf/ur5_robot.urdf")))
    _check(tmp_path, path)
