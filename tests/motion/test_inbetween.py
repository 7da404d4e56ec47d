"""Keyframed figures: keys, holds, ball joints, scalars, limits, errors.

Keys hit exactly, holds, ball joints through slerp of their rotation (checked
against scipy on FK), scalars by the cubic, limits clamped and reported, bad keys refused.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, Slerp

from nlpik.errors import MotionError
from nlpik.figure import humanoid
from nlpik.kinematics import kinematics
from nlpik.motion.inbetween import inbetween
from nlpik.motion.keyframes import Keyframe, resolve_keyframes
from nlpik.motion.trajectory import frame_times
from nlpik.motion.velocity import velocity_curve

FIG = humanoid()
KEYS = [
    Keyframe(0.0, joints=(("right_shoulder", [0, -40, -30]), ("right_elbow", -30))),
    Keyframe(
        1.0,
        joints=(("right_shoulder", [-30, -70, -60]), ("right_elbow", -90), ("neck", [10, 5, -20])),
    ),
    Keyframe(2.0, joints=(("right_elbow", -45),)),
    Keyframe(3.0, joints=(("right_shoulder", [0, -20, 10]), ("right_elbow", -10))),
]


def keys(units="deg"):
    return resolve_keyframes(FIG, KEYS, units=units)


def local_rotation(q, joint):
    """The joint's rotation relative to its parent link, from FK (not from the inbetweener)."""
    kin = kinematics(FIG)
    _, R = kin.links(q)
    i, p = FIG.joint_index[joint], FIG.joint_index[FIG.joint(joint).parent]
    return Rotation.from_matrix(np.einsum("...ji,...jk->...ik", R[..., p, :, :], R[..., i, :, :]))


@pytest.mark.parametrize("rotation", ["squad", "slerp"])
def test_keys_are_hit_exactly_at_their_times(rotation):
    k = keys()
    t = frame_times(3.0, 30)
    ib = inbetween(k, t, velocity_curve("sine"), rotation)
    for tk, q in zip(k.times, k.poses, strict=False):
        assert np.array_equal(ib.frames[np.isclose(t, tk, atol=0)][0], q)


def test_held_joints_stay_still_between_equal_keys():
    k = keys()
    t = frame_times(3.0, 30)
    ib = inbetween(k, t, velocity_curve("constant"))
    sl = FIG.dof_slice("right_shoulder")
    seg = (t >= 1.0) & (t <= 2.0)  # key 2 holds the shoulder of key 1
    assert np.all(ib.frames[seg, sl] == k.poses[1, sl])
    assert np.all(ib.frames[:, FIG.dof_slice("left_knee")] == 0.0)  # never keyed: rest


def test_ball_joint_follows_slerp_of_its_rotation_not_per_angle_lerp():
    k = keys()
    t = np.linspace(0, 1, 21)
    ib = inbetween(k, t, velocity_curve("constant"), "slerp")
    R = local_rotation(ib.frames, "right_shoulder")
    ends = local_rotation(k.poses[:2], "right_shoulder")
    ref = Slerp([0, 1], ends)(t)
    assert np.max((R * ref.inv()).magnitude()) < 1e-9
    lerp = (1 - t)[:, None] * k.poses[0] + t[:, None] * k.poses[1]
    assert np.max((local_rotation(lerp, "right_shoulder") * ref.inv()).magnitude()) > 1e-2


def test_scalar_joints_follow_the_natural_cubic_in_eased_time():
    k = keys()
    t = frame_times(3.0, 20)
    v = velocity_curve("smoothstep")
    ib = inbetween(k, t, v, scalar="natural")
    i = FIG.dof_index["right_elbow"]
    seg = np.clip(np.searchsorted(k.times, t, side="right") - 1, 0, 2)
    warped = k.times[seg] + v.fraction(t - k.times[seg])
    ref = CubicSpline(k.times, k.poses[:, i], bc_type="natural")(warped)
    assert np.allclose(ib.frames[:, i], np.clip(ref, FIG.lower[i], FIG.upper[i]), atol=1e-12)


def test_inbetweens_beyond_the_limits_are_clamped_and_reported():
    # the elbow's upper limit is 0: a natural cubic through -5, -140, -5 deg overshoots above 0
    k = resolve_keyframes(
        FIG,
        [
            Keyframe(0, joints=(("right_elbow", -5),)),
            Keyframe(1, joints=(("right_elbow", -140),)),
            Keyframe(2, joints=(("right_elbow", -5),)),
            Keyframe(2.2, joints=(("right_elbow", -100),)),
        ],
        units="deg",
    )
    ib = inbetween(k, frame_times(2.2, 50), velocity_curve("constant"))
    i = FIG.dof_index["right_elbow"]
    assert ib.clamped.sum() > 0 and "right_elbow" in ib.clamped_coordinates
    assert np.all(ib.frames[:, i] <= FIG.upper[i]) and ib.clamp_amount.max() > 0
    assert any("clamped" in n for n in ib.notes)


@pytest.mark.parametrize(
    "key,needle",
    [
        (
            [Keyframe(0.0, values=(0.0,) * 49)],
            "keyframes[0].values: has 49 numbers; figure 'humanoid' has 50",
        ),
        (
            [Keyframe(0.0, joints=(("rigth_elbow", -10),))],
            "no joint 'rigth_elbow' (did you mean 'right_elbow'?)",
        ),
        ([Keyframe(0.0, joints=(("right_shoulder", [1, 2]),))], "takes 3 numbers"),
        (
            [
                Keyframe(1.0, joints=(("neck", [0, 0, 0]),)),
                Keyframe(1.0, joints=(("head", [0, 0, 0]),)),
            ],
            "keyframes[1].time: 1 s repeats keyframes[0].time",
        ),
        (
            [Keyframe(0.0, joints=(("right_elbow", 30),))],
            "outside the joint's limits [-150, 0] deg",
        ),
        ([], "at least one keyframe"),
    ],
)
def test_bad_keyframes_are_one_line_errors(key, needle):
    with pytest.raises(MotionError) as e:
        resolve_keyframes(FIG, key, units="deg", what="wave.toml: keyframes")
    assert (
        needle in str(e.value)
        and str(e.value).startswith("wave.toml: keyframes")
        and "\n" not in str(e.value)
    )


def test_squad_inbetweens_are_c1_in_time_across_an_uneven_key():
    # keys at t = 0, 1, 4 (an animator's keys are uneven): the shoulder's angular velocity, read
    # from FK of the frames, is the same just before and just after the middle key
    uneven = [
        Keyframe(0.0, joints=(("right_shoulder", [0, -40, -30]),)),
        Keyframe(1.0, joints=(("right_shoulder", [-30, -70, -60]),)),
        Keyframe(4.0, joints=(("right_shoulder", [20, -20, 10]),)),
    ]
    k = resolve_keyframes(FIG, uneven, units="deg")
    h = 1e-5
    t = np.array([1 - 2 * h, 1 - h, 1.0, 1 + h, 1 + 2 * h])
    R = local_rotation(inbetween(k, t, velocity_curve("constant")).frames, "right_shoulder")
    left = (R[2] * R[1].inv()).as_rotvec() / h
    right = (R[3] * R[2].inv()).as_rotvec() / h
    assert np.linalg.norm(left) > 0.1
    assert np.linalg.norm(left - right) <= 0.01 * np.linalg.norm(right), (left, right)
