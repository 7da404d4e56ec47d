"""Frames along a path: rotation-minimising (no twist about the tangent) and the up frame."""

from __future__ import annotations

import numpy as np
import pytest

from nlpik.errors import MotionError
from nlpik.motion.frames import path_frames
from nlpik.motion.paths import motion_path


def _helix_points(n=24, turns=2.0):
    a = np.linspace(0, 2 * np.pi * turns, n)
    return np.stack([np.cos(a), np.sin(a), 0.3 * a], 1)


def test_rmf_is_orthonormal_tangent_first_and_does_not_twist():
    path = motion_path("catmull-rom", _helix_points())
    u = np.linspace(0, 1, 801)
    F = path_frames(path, u, substeps=16)
    assert np.allclose(np.einsum("nji,njk->nik", F, F), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(F), 1.0)
    d = path.derivative(u)
    assert np.allclose(F[:, :, 0], d / np.linalg.norm(d, axis=1, keepdims=True), atol=1e-12)
    # angular velocity between frames: its component along the tangent is the twist
    rel = np.einsum("nji,njk->nik", F[:-1], F[1:])  # in the body frame
    twist = 0.5 * (rel[:, 2, 1] - rel[:, 1, 2])  # about the body's first axis (the tangent)
    turn = (
        np.linalg.norm(
            np.stack([rel[:, 0, 2] - rel[:, 2, 0], rel[:, 1, 0] - rel[:, 0, 1]], 1), axis=1
        )
        / 2
    )
    assert np.max(np.abs(twist / turn)) < 1e-3
    # the up frame on the same helix does twist (about 0.3 rad per rad of turn)
    G = path_frames(path, u, method="up")
    rel = np.einsum("nji,njk->nik", G[:-1], G[1:])
    assert np.median(np.abs(0.5 * (rel[:, 2, 1] - rel[:, 1, 2])) / turn) > 0.1


def test_rmf_of_a_planar_curve_keeps_the_plane_normal():
    P = np.array([[0, 0, 0], [1, 0.5, 0], [2, -0.3, 0], [3, 0.8, 0], [4, 0, 0]], float)
    F = path_frames(motion_path("natural", P), np.linspace(0, 1, 50), up=(0, 0, 1))
    assert np.allclose(F[:, :, 1], [0, 0, 1], atol=1e-9)


def test_up_frame_keeps_up_and_refuses_a_vertical_tangent():
    P = np.array([[0, 0, 0], [1, 1, 0.2], [2, 0, 0.4], [3, 1, 0.1]], float)
    F = path_frames(motion_path("catmull-rom", P), np.linspace(0, 1, 30), method="up")
    # up in the (t, n) plane
    assert np.allclose(np.einsum("nij,j->ni", F, [0, 0, 1])[:, 2], 0.0, atol=1e-12)
    vertical = motion_path("linear", [[0, 0, 0], [0, 0, 1]])
    with pytest.raises(MotionError, match="parallel to up"):
        path_frames(vertical, [0.0, 0.5], method="up")
    with pytest.raises(MotionError, match="valid: 'rmf'"):
        path_frames(vertical, [0.0], method="frenet")
