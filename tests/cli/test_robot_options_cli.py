"""``--floating`` and ``--free-mimic`` on the commands that load a figure."""

from __future__ import annotations

import json

import numpy as np
from scipy.spatial.transform import Rotation

from nlpik.cli import main

GRIPPER = """<robot name="g"><link name="base"/><link name="left"/><link name="right"/>
  <joint name="left" type="prismatic"><parent link="base"/><child link="left"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04"/></joint>
  <joint name="right" type="prismatic"><parent link="base"/><child link="right"/><axis xyz="0 1 0"/>
    <limit lower="-0.04" upper="0"/><mimic joint="left" multiplier="-1"/></joint>
</robot>"""


def _json(capsys, argv):
    rc = main(argv)
    out = capsys.readouterr()
    assert rc == 0, out.err
    return json.loads(out.out)


def _error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    return err[0]


def test_fk_floating_turns_the_whole_figure_with_the_root(capsys):
    v = [0.0, 0.0, np.pi / 2]
    doc = _json(
        capsys,
        [
            "fk",
            "chain-2",
            "--floating",
            "--joint",
            "root_rot=0,0,90deg",
            "--joint",
            "root_xyz=0.1,0.2,0.3",
            "--json",
        ],
    )
    assert doc["figure"] == "chain-2-floating" and doc["dof"] == 8
    assert doc["dof_names"][:6] == [f"root_xyz[{i}]" for i in range(3)] + [
        f"root_rot[{i}]" for i in range(3)
    ]
    R = Rotation.from_rotvec(v).as_matrix()
    np.testing.assert_allclose(
        doc["sites"]["tip"]["position"], np.array([0.1, 0.2, 0.3]) + R @ [1.0, 0, 0], atol=1e-12
    )
    np.testing.assert_allclose(doc["sites"]["base"]["rotation"], R, atol=1e-12)


def test_figures_floating_lists_six_more_dof(capsys):
    fixed = {r["name"]: r["dof"] for r in _json(capsys, ["figures", "--json"])}
    floating = {r["name"]: r["dof"] for r in _json(capsys, ["figures", "--json", "--floating"])}
    assert all(floating[n + ("-floating")] == d + 6 for n, d in fixed.items())


def test_solve_floating_humanoid_moves_the_pelvis_to_reach(capsys):
    doc = _json(
        capsys,
        [
            "solve",
            "humanoid",
            "--floating",
            "--goal",
            "position:pelvis:0.3,0.2,0.9",
            "--goal",
            "position:left_hand:0.6,0.5,1.2",
            "--json",
        ],
    )
    assert doc["success"] and doc["dof"] == 56
    # root_xyz sits at z = 1 at rest
    assert np.linalg.norm(np.array(doc["q"][:3]) - [0.3, 0.2, -0.1]) < 1e-3


def test_mimic_joints_follow_or_stay_free_from_the_command_line(capsys, tmp_path):
    path = tmp_path / "g.urdf"
    path.write_text(GRIPPER)
    doc = _json(capsys, ["fk", str(path), "--joint", "left=0.03", "--json"])
    assert doc["dof_names"] == ["left"] and doc["full_dof_names"] == ["left", "right"]
    assert doc["full_q"] == [0.03, -0.03]
    np.testing.assert_allclose(doc["sites"]["right"]["position"], [0, -0.03, 0], atol=1e-15)
    free = _json(capsys, ["fk", str(path), "--free-mimic", "--joint", "right=-0.01", "--json"])
    assert free["dof_names"] == ["left", "right"] and "full_q" not in free
    np.testing.assert_allclose(free["sites"]["right"]["position"], [0, -0.01, 0], atol=1e-15)
    line = _error(capsys, ["fk", str(path), "--joint", "right=0.01"])
    assert "'right' mimics 'left'" in line and "--free-mimic" in line
    line = _error(capsys, ["fk", str(tmp_path / "x.bvh"), "--floating"])
    assert "x.bvh" in line and "floating_base" in line
