"""A multi-axis joint's rotation back to its angles: against FK, nearest branch, gimbal lock."""

from __future__ import annotations

import numpy as np
import pytest

from nlpik.figure import Figure, humanoid, revolute
from nlpik.figure.bvh import load_bvh
from nlpik.figure.io import sample_path
from nlpik.kinematics import kinematics
from nlpik.motion.joint_rotation import angles_near, davenport_ok, joint_quat, track_angles
from nlpik.spatial import quat_to_matrix


def one_joint(letters: str) -> Figure:
    return Figure("j", (revolute("ball", None, letters),))


@pytest.mark.parametrize("letters", ["yxz", "zyx", "zxy", "xyz", "zyz", "xzx"])
def test_joint_quaternion_is_the_fk_rotation_and_converts_back(letters):
    fig = one_joint(letters)
    kin = kinematics(fig)
    rng = np.random.default_rng(0)
    axes = np.asarray(fig.joints[0].axes)
    for theta in rng.uniform(-3, 3, (50, 3)):
        R_fk = kin.links(theta)[1][0]
        q = joint_quat(axes, theta)
        assert np.allclose(quat_to_matrix(q), R_fk, atol=1e-13)
        back = angles_near(axes, q, theta + rng.normal(0, 0.3, 3))
        assert np.allclose(back, theta, atol=1e-9)
        other = angles_near(axes, q, rng.uniform(-9, 9, 3))  # any branch: still the same rotation
        assert np.allclose(kin.links(other)[1][0], R_fk, atol=1e-12)


def test_every_three_axis_joint_of_the_builtin_and_bvh_figures_converts():
    figs = [humanoid(), humanoid(hands=True), load_bvh(sample_path("walk.bvh")).figure]
    balls = [j for f in figs for j in f.joints if j.type == "revolute" and j.dof == 3]
    assert len(balls) > 20 and all(davenport_ok(j.axes) for j in balls)
    assert not davenport_ok([[1, 0, 0], [0.6, 0.8, 0], [0, 0, 1]])


def test_tracking_a_full_turn_neither_wraps_nor_flips():
    axes = np.eye(3)[[2, 0, 1]]  # zxy, a BVH order
    theta = np.stack(
        [
            np.linspace(0, 4 * np.pi, 400),
            0.3 * np.sin(np.linspace(0, 6, 400)),
            np.linspace(0, -3 * np.pi, 400),
        ],
        1,
    )
    got = track_angles(axes, joint_quat(axes, theta), theta[0])
    assert np.allclose(got, theta, atol=1e-9)


def test_gimbal_lock_keeps_the_last_angle_and_the_rotation():
    axes = np.eye(3)[[1, 0, 2]]  # yxz: locked at x = +-90 deg
    theta = np.array([0.3, np.pi / 2, 0.5])
    q = joint_quat(axes, theta)
    got = angles_near(axes, q, np.array([0.25, 1.5, 0.45]))
    assert got[2] == pytest.approx(0.45)
    assert np.allclose(quat_to_matrix(joint_quat(axes, got)), quat_to_matrix(q), atol=1e-12)
