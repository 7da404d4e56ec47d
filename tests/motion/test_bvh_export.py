"""BVH export -> nlpik's own BVH importer: the figure and the frames within 1e-9."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nlpik.errors import MotionError
from nlpik.figure import chain, humanoid, octopus
from nlpik.figure.bvh import load_bvh
from nlpik.figure.io import sample_path
from nlpik.kinematics import kinematics
from nlpik.motion.bvh_export import write_bvh


def test_a_bvh_figure_round_trips_exactly(tmp_path):
    clip = load_bvh(sample_path("walk.bvh"))
    back = load_bvh(write_bvh(clip.figure, clip.frames, clip.frame_time, tmp_path / "walk.bvh"))
    assert back.figure.joints == clip.figure.joints and back.figure.sites == clip.figure.sites
    assert np.max(np.abs(back.frames - clip.frames)) < 1e-9
    assert back.frame_time == pytest.approx(clip.frame_time, rel=1e-15)


@pytest.mark.parametrize(
    "fig", [humanoid(), humanoid(root="floating"), chain(12)], ids=lambda f: f.name
)
def test_builtin_figures_round_trip_by_name(tmp_path, fig):
    Q = fig.random_q(3, n=6)
    back = load_bvh(write_bvh(fig, Q, 1 / 24, tmp_path / "f.bvh"))
    g = back.figure
    balls = [j for j in fig.joints if j.type == "ball"]
    for j in fig.joints:  # same joints (BVH keeps no limits; the importer orders them depth first)
        h = g.joint(j.name)
        if j.type == "ball":  # written as Z, X, Y rotation channels: a revolute ZXY joint
            assert (h.parent, h.type, h.axes) == (
                j.parent,
                "revolute",
                ((0, 0, 1), (1, 0, 0), (0, 1, 0)),
            )
        else:
            assert (h.parent, h.type, h.axes) == (j.parent, j.type, j.axes)
        assert np.allclose(h.origin_xyz, j.origin_xyz, atol=1e-12)
    rest = [n for n in fig.dof_names if not any(n.startswith(b.name + "[") for b in balls)]
    cols = [g.dof_index[n] for n in rest]
    assert np.max(np.abs(back.frames[:, cols] - Q[:, [fig.dof_index[n] for n in rest]])) < 1e-9
    for b in balls:  # the Euler angles read back make the rotation of the rotation vector
        sl, hs = fig.dof_slice(b.name), g.dof_slice(b.name)
        for q, e in zip(Q[:, sl], back.frames[:, hs], strict=True):
            R = Rotation.from_euler("ZXY", e).as_matrix()
            assert np.max(np.abs(R - Rotation.from_rotvec(q).as_matrix())) < 1e-9
    P1, R1 = kinematics(fig).links(Q)
    P2, R2 = kinematics(g).links(back.frames)
    rows = [g.joint_index[j.name] for j in fig.joints]
    assert np.max(np.abs(P2[:, rows] - P1)) < 1e-9 and np.max(np.abs(R2[:, rows] - R1)) < 1e-9
    S1, _ = kinematics(fig).sites(Q)  # every site comes back as an End Site at the same place
    S2, _ = kinematics(g).sites(back.frames)
    for s in fig.sites:
        if s.parent is None:
            continue
        d = np.min(np.max(np.abs(S2 - S1[:, fig.site_index[s.name]][:, None, :]), axis=(0, 2)))
        assert d < 1e-9
    assert back.frame_time == pytest.approx(1 / 24)


def test_figures_bvh_cannot_hold_are_refused_naming_the_joint(tmp_path):
    with pytest.raises(MotionError, match="joint 'arm1_0' has a rotated origin"):
        write_bvh(octopus(2, 3), np.zeros((1, 6)), 0.1, tmp_path / "o.bvh")
    with pytest.raises(MotionError, match="frame_time"):
        write_bvh(chain(3), np.zeros((1, 3)), 0.0, tmp_path / "c.bvh")
