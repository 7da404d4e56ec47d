"""BVH export read by independent readers: bvhio (structure, frame count and time, joint
positions to its single precision) and a double-precision reading of the file written from the
format (every joint's and site's world frame within 1e-9 of nlpik's FK), for built-in, URDF
(rotated origins, arbitrary axes, mimic joints), floating and BVH figures; and nlpik's own
importer reading it back with the same link frames.
"""

from __future__ import annotations

import numpy as np
import pytest
from bvh_reference import bvhio_positions, float64_frames

from nlpik.figure import chain, humanoid, octopus
from nlpik.figure.bvh import load_bvh
from nlpik.figure.io import load_figure, sample_path
from nlpik.figure.urdf import load_urdf
from nlpik.kinematics import kinematics
from nlpik.motion.bvh_export import bvh_text, write_bvh

SCALE = 0.01


def _robot(rel: str):
    from robot_models import robot_urdf

    return load_figure(robot_urdf(rel))


GRIPPER = """<robot name="g"><link name="base"/><link name="palm"/><link name="l"/><link name="r"/>
  <link name="tool"/>
  <joint name="wrist" type="revolute"><parent link="base"/><child link="palm"/>
    <origin xyz="0 0 0.1" rpy="0.3 -0.2 1.1"/><axis xyz="0.2 0.5 -1"/>
    <limit lower="-3" upper="3"/></joint>
  <joint name="left" type="prismatic"><parent link="palm"/><child link="l"/>
    <origin xyz="0 0.02 0.05" rpy="0 0 0.4"/><axis xyz="0 1 1"/><limit lower="0" upper="0.04"/>
  </joint>
  <joint name="right" type="prismatic"><parent link="palm"/><child link="r"/>
    <origin xyz="0 -0.02 0.05"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.04"/>
    <mimic joint="left" multiplier="1" offset="0"/></joint>
  <joint name="tcp" type="fixed"><parent link="palm"/><child link="tool"/>
    <origin xyz="0 0 0.12" rpy="3.14159 0 0"/></joint>
</robot>"""


def _gripper(tmp_path):
    path = tmp_path / "gripper.urdf"
    path.write_text(GRIPPER)
    return load_urdf(path)


FIGURES = {
    "humanoid": lambda tmp: humanoid(),
    "humanoid-floating": lambda tmp: humanoid(root="floating"),
    "chain-12": lambda tmp: chain(12),
    "octopus-2x3": lambda tmp: octopus(2, 3),
    "panda-urdf": lambda tmp: load_figure(sample_path("panda.urdf")),
    "panda-urdf-floating": lambda tmp: load_figure(sample_path("panda.urdf"), floating_base=True),
    "gripper-urdf-mimic": _gripper,
    "ur5-urdf": lambda tmp: _robot("ur_description/urdf/ur5_robot.urdf"),
    "talos-urdf": lambda tmp: _robot("talos_data/robots/talos_reduced.urdf"),
    "walk-bvh": lambda tmp: load_bvh(sample_path("walk.bvh")).figure,
}


def _frames(fig, n=5, seed=3):
    Q = fig.random_q(seed, n=n)
    # limits of ±inf (BVH, floating roots) draw wide values: keep them a plausible size
    return np.clip(Q, -2.0, 2.0)


def _check_against_fk(fig, Q, path, frame_time):
    """Every joint and site of ``fig`` in the double-precision reading of ``path``."""
    header, frames = float64_frames(path)
    assert header["frames"] == len(Q)
    assert header["frame_time_text"] == repr(frame_time)
    for name, nd in header["nodes"].items():  # readers that add channels to OFFSET agree
        for ch in nd["channels"]:
            if ch.endswith("position"):
                assert nd["offset"]["XYZ".index(ch[0])] == 0.0, f"{name}: OFFSET along {ch}"
    P, R = kinematics(fig).links(Q)
    worst = 0.0
    for j in fig.joints:
        name = j.name
        if name not in frames and name.endswith("_position"):
            continue  # written together with its revolute child (a BVH joint's two runs)
        Rb, pb = frames[name]
        k = fig.joint_index[name]
        worst = max(worst, np.max(np.abs(pb * SCALE - P[:, k])), np.max(np.abs(Rb - R[:, k])))
    S, SR = kinematics(fig).sites(Q)
    for s in fig.sites:
        if s.parent is not None and s.name == f"{s.parent}_site" and not any(s.xyz):
            continue  # a BVH importer's own site: every joint's origin, checked above
        i = fig.site_index[s.name]
        named = [n for n in (s.name, f"{s.name}_site") if n in frames]
        if named:
            Rb, pb = frames[named[0]]
            worst = max(worst, np.max(np.abs(Rb - SR[:, i])))
        else:
            _, pb = frames[f"{s.parent}/End Site"]
        worst = max(worst, np.max(np.abs(pb * SCALE - S[:, i])))
    assert worst < 1e-9, f"largest difference from nlpik's FK: {worst:.3g}"
    return header


@pytest.mark.parametrize("which", list(FIGURES))
def test_every_joint_and_site_reads_back_at_nlpik_fk(tmp_path, which):
    fig = FIGURES[which](tmp_path)
    Q = _frames(fig)
    path = write_bvh(fig, Q, 0.04, tmp_path / "f.bvh")
    header = _check_against_fk(fig, Q, path, 0.04)
    # bvhio reads the same joints, channels and frames, and puts them where nlpik's FK does
    bv_header, positions = bvhio_positions(path)
    assert bv_header["frames"] == len(Q) and bv_header["frame_time"] == 0.04
    ours = {n: nd["channels"] for n, nd in header["nodes"].items() if "/" not in n}
    assert bv_header["channels"] == ours
    _, frames = float64_frames(path)
    size = max(np.max(np.abs(p)) for _, p in frames.values()) + 1.0
    for name, p in positions.items():
        assert np.max(np.abs(p - frames[name][1])) < 2e-6 * size, name
    # nlpik's importer: the same link frames by name
    back = load_bvh(path)
    P1, R1 = kinematics(fig).links(Q)
    P2, R2 = kinematics(back.figure).links(back.frames)
    for j in fig.joints:
        if j.name in back.figure.joint_index:
            k, m = fig.joint_index[j.name], back.figure.joint_index[j.name]
            assert np.max(np.abs(P2[:, m] - P1[:, k])) < 1e-9
            assert np.max(np.abs(R2[:, m] - R1[:, k])) < 1e-9


def test_the_file_has_the_standard_shape():
    fig = load_figure(sample_path("panda.urdf"))
    text = bvh_text(fig, fig.rest[None], 1 / 30)
    lines = [ln.strip() for ln in text.splitlines()]
    assert sum(ln.startswith("ROOT") for ln in lines) == 1
    joints = [i for i, ln in enumerate(lines) if ln.startswith(("ROOT", "JOINT"))]
    assert all(lines[i + 3].startswith("CHANNELS") for i in joints)
    assert "Frame Time: 0.03333333333333333" in lines
    # a plain one-axis joint keeps one channel; a rotated URDF origin is three Euler channels
    channels = {lines[i].split()[1]: lines[i + 3].split()[1:] for i in joints}
    assert channels["panda_joint1"] == ["1", "Zrotation"]
    assert channels["panda_joint2"][0] == "3"
    assert sorted(c[0] for c in channels["panda_joint2"][1:]) == ["X", "Y", "Z"]


def test_a_bvh_figure_round_trips_exactly(tmp_path):
    clip = load_bvh(sample_path("walk.bvh"))
    back = load_bvh(write_bvh(clip.figure, clip.frames, clip.frame_time, tmp_path / "walk.bvh"))
    assert back.figure.joints == clip.figure.joints and back.figure.sites == clip.figure.sites
    assert np.max(np.abs(back.frames - clip.frames)) < 1e-9
    assert back.frame_time == clip.frame_time


def test_bad_export_arguments_are_refused(tmp_path):
    from nlpik.errors import MotionError

    with pytest.raises(MotionError, match="frame_time"):
        write_bvh(chain(3), np.zeros((1, 3)), 0.0, tmp_path / "c.bvh")
    with pytest.raises(MotionError, match="scale"):
        write_bvh(chain(3), np.zeros((1, 3)), 0.1, tmp_path / "c.bvh", scale=-1)
    assert not (tmp_path / "c.bvh").exists()
