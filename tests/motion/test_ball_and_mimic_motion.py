"""Motion on figures with a ball joint (the floating humanoid's root) and with mimic joints.

The ball joint is inbetweened by slerp of its rotation (checked against scipy's Slerp on FK) and
written to BVH as Euler channels; a mimic figure's BVH holds the computed mimic coordinates.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from nlpik.errors import MotionError
from nlpik.figure import humanoid
from nlpik.figure.bvh import load_bvh
from nlpik.figure.urdf import load_urdf
from nlpik.kinematics import kinematics
from nlpik.motion.bvh_export import write_bvh
from nlpik.motion.inbetween import inbetween
from nlpik.motion.keyframes import Keyframe, resolve_keyframes
from nlpik.motion.velocity import velocity_curve

FIG = humanoid(root="floating")
GRIPPER = """<robot name="g"><link name="base"/><link name="palm"/><link name="left"/>
  <link name="right"/>
  <joint name="wrist" type="revolute"><parent link="base"/><child link="palm"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3"/></joint>
  <joint name="left" type="prismatic"><parent link="palm"/><child link="left"/>
    <origin xyz="0 0.02 0.05"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04"/></joint>
  <joint name="right" type="prismatic"><parent link="palm"/><child link="right"/>
    <origin xyz="0 -0.02 0.05"/><axis xyz="0 1 0"/><limit lower="-0.04" upper="0"/>
    <mimic joint="left" multiplier="-1"/></joint>
</robot>"""


def pelvis_rotation(frames) -> Rotation:
    _, R = kinematics(FIG).links(frames)
    return Rotation.from_matrix(R[..., FIG.joint_index["pelvis_link"], :, :])


@pytest.mark.parametrize("end", [[0.0, 0.0, 3.0], [2.0, -1.5, 1.0]])
def test_a_ball_root_is_slerped_not_lerped_per_component(end):
    keys = resolve_keyframes(
        FIG,
        [
            Keyframe(0.0, joints=(("root_rot", [0.3, 0.2, -2.9]),)),
            Keyframe(1.0, joints=(("root_rot", end),)),
        ],
        units="rad",
    )
    t = np.linspace(0.0, 1.0, 21)
    ib = inbetween(keys, t, velocity_curve("constant"), "slerp")
    assert ib.methods["root_rot"] == "slerp"
    ends = Rotation.from_rotvec([[0.3, 0.2, -2.9], end])
    ref = Slerp([0.0, 1.0], ends)(t)
    assert np.max((pelvis_rotation(ib.frames) * ref.inv()).magnitude()) < 1e-9
    assert np.all(np.abs(ib.frames[:, 3:6]) <= np.pi)  # inside the ball joint's box
    lerp = (1 - t)[:, None] * keys.poses[0] + t[:, None] * keys.poses[1]
    assert np.max((pelvis_rotation(lerp) * ref.inv()).magnitude()) > 1e-2


def test_a_ball_joint_goes_to_bvh_as_euler_channels_with_the_same_frames(tmp_path):
    Q = FIG.random_q(2, n=5)
    back = load_bvh(write_bvh(FIG, Q, 1 / 30, tmp_path / "floating.bvh"))
    root = back.figure.joint("root_rot")  # three Euler channels: a revolute joint, 3 axes
    assert root.type == "revolute" and sorted(root.axes) == [(0, 0, 1), (0, 1, 0), (1, 0, 0)]
    P1, R1 = kinematics(FIG).links(Q)
    P2, R2 = kinematics(back.figure).links(back.frames)
    rows = [back.figure.joint_index[j.name] for j in FIG.joints]
    assert np.max(np.abs(P2[:, rows] - P1)) < 1e-9 and np.max(np.abs(R2[:, rows] - R1)) < 1e-9


def test_a_mimic_figure_goes_to_bvh_with_its_mimic_coordinates(tmp_path):
    fig = load_urdf(GRIPPER)
    Q = np.array([[0.0, 0.0], [0.4, 0.01], [-1.0, 0.035]])
    back = load_bvh(write_bvh(fig, Q, 0.1, tmp_path / "g.bvh"))
    assert back.figure.dof == 3  # the mimic joint reads back as a free joint
    right = back.frames[:, back.figure.dof_slice("right")]  # its y position channel
    np.testing.assert_allclose(right.ravel(), -Q[:, 1] - 0.02, atol=1e-15)
    P1, _ = kinematics(fig).links(Q)
    P2, _ = kinematics(back.figure).links(back.frames)
    rows = [back.figure.joint_index[j.name] for j in fig.joints]
    assert np.max(np.abs(P2[:, rows] - P1)) < 1e-9


def test_a_mimic_joint_cannot_be_keyed():
    fig = load_urdf(GRIPPER)
    with pytest.raises(MotionError, match="joint 'right' mimics 'left'.*key 'left'"):
        resolve_keyframes(fig, [Keyframe(0.0, joints=(("right", -0.01),))])
    keys = resolve_keyframes(
        fig,
        [
            Keyframe(0.0, joints=(("left", 0.01),)),
            Keyframe(1.0, joints=(("left", 0.03), ("wrist", 1.0))),
        ],
    )
    assert keys.poses.shape == (2, 2)


def test_a_ball_root_turns_with_its_path(tmp_path):
    from nlpik.motion.animate import animate
    from nlpik.motion.config import load_motion_config

    path = tmp_path / "walk.toml"
    path.write_text("""
[motion]
duration = 1.0
fps = 20
[figure]
name = "humanoid"
params = { root = "floating" }
[[keyframes]]
time = 0.0
joints = { root_rot = [0.0, 0.0, 0.5] }
[root]
origin = "start"
follow = true
path = { kind = "catmull-rom", points = [[0, 0, 0], [0.5, 0.5, 0], [1.0, 0, 0]] }
""")
    cfg = load_motion_config(path)
    clip = animate(cfg)
    # z is up: the turn since t = 0 is about z by the change of the tangent's heading atan2(ty, tx)
    tangent = cfg.root.motion.tangent(clip.times)
    heading = np.arctan2(tangent[:, 1], tangent[:, 0])
    assert np.ptp(heading) > 1.0
    R = pelvis_rotation(clip.frames).as_matrix()
    for k in range(clip.n_frames):
        turn = Rotation.from_rotvec([0.0, 0.0, heading[k] - heading[0]]).as_matrix()
        np.testing.assert_allclose(R[k] @ R[0].T, turn, atol=1e-6)
    assert np.all(np.abs(clip.frames[:, 3:6]) <= np.pi)
