"""The whole-body parts of the command line: ``fk --com``, the inline forms of the new goal kinds
and ``--obstacle`` in ``solve``, their refusals (exit code 2, one line), and ``run --dry-run``
refusing back ends that cannot take them."""

from __future__ import annotations

import json
import sysconfig
from pathlib import Path

import numpy as np
import pytest

from nlpik.cli import main
from nlpik.figure import humanoid
from nlpik.kinematics.fk import kinematics

HUMAN_URDF = Path(sysconfig.get_paths()["purelib"]) / (
    "cmeel.prefix/share/example-robot-data/robots/human_description/robots/human.urdf"
)


def test_fk_com_prints_the_centre_of_mass_and_total_mass(capsys):
    assert main(["fk", "humanoid", "--com", "--json", "--joint", "left_knee=1.0"]) == 0
    doc = json.loads(capsys.readouterr().out)
    fig = humanoid()
    q = fig.rest.copy()
    q[fig.dof_index["left_knee"]] = 1.0
    np.testing.assert_allclose(doc["com"]["position"], kinematics(fig).com(q), atol=1e-15)
    assert doc["com"]["total_mass"] == 73.0 and doc["com"]["undeclared"] == []
    assert main(["fk", "humanoid", "--com"]) == 0
    assert "total mass 73 kg" in capsys.readouterr().out


def test_fk_com_of_a_urdf_names_links_without_mass(capsys):
    assert main(["fk", str(HUMAN_URDF), "--com", "--site", "middle_pelvis"]) == 0
    assert "massless, no mass given: left_upperleg_virtual" in capsys.readouterr().out


def test_solve_with_support_collision_and_an_obstacle(capsys):
    args = [
        "solve",
        "humanoid",
        "--goal",
        "position:right_hand:0.45,-0.35,1.0",
        "--goal",
        "collision:0.0!",
        "--obstacle",
        "sphere:0.3,-0.3,1.25:0.08",
        "--goal",
        "com:0.0,0.0!",
        "--solver",
        "ipopt",
        "--json",
    ]
    assert main(args) == 0, capsys.readouterr().err
    doc = json.loads(capsys.readouterr().out)
    kinds = [g["kind"] for g in doc["goals"]]
    assert kinds == ["position", "collision", "com"]
    spec = doc["goals"][1]["spec"]
    assert spec["obstacles"] == [{"shape": "sphere", "center": [0.3, -0.3, 1.25], "radius": 0.08}]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--goal", "relative:left_hand:position:left_hand:0,0,0"], "same site 'left_hand'"),
        (["--goal", "support:"], "expected the form support:SITE"),
        (["--goal", "collision", "--obstacle", "sphere:0,0,1:-0.1"], "radius must be >= 0"),
        (
            ["--goal", "position:left_hand:0,0,1", "--obstacle", "sphere:0,0,1:0.1"],
            "needs a collision goal",
        ),
        (["--goal", "support:left_foot,nofoot"], "has no site 'nofoot'"),
    ],
)
def test_bad_whole_body_input_exits_2_with_one_line(capsys, args, message):
    assert main(["solve", "humanoid", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err


def test_a_com_goal_on_a_urdf_without_inertials_names_the_links(capsys):
    assert main(["solve", str(HUMAN_URDF), "--goal", "com:0,0,1"]) == 2
    err = capsys.readouterr().err
    assert "left_upperleg_virtual" in err and "massless=True" in err


def test_dry_run_refuses_back_ends_that_cannot_take_hard_collision_or_support(tmp_path, capsys):
    cfg = tmp_path / "wb.toml"
    cfg.write_text(
        """
[experiment]
name = "wb"

[[figures]]
name = "humanoid"

[[goal_sets]]
name = "balance"
goals = [
    "position:right_hand",
    { kind = "support", sites = ["left_foot", "right_foot", "left_toe_tip"], margin = 0.02 },
    { kind = "collision" },
]
hard = [1, 2]
targets = 1

[[solvers]]
name = "ipopt"

[[solvers]]
name = "dls"

[[solvers]]
name = "ccd"
"""
    )
    assert main(["run", str(cfg), "--dry-run", "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "refused" in out
    for name in ("dls", "ccd"):
        assert any(name in line and "balance" in line for line in out.splitlines()), out
    assert not any("ipopt" in line and "refus" in line for line in out.splitlines())


def _one_line_exit_2(argv, capsys, message):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err, err


def test_an_mjcf_include_outside_its_folder_exits_2_in_one_line(tmp_path, capsys):
    (tmp_path / "other.xml").write_text("<mujoco><worldbody/></mujoco>")
    (tmp_path / "model").mkdir()
    (tmp_path / "model" / "m.xml").write_text('<mujoco><include file="../other.xml"/></mujoco>')
    _one_line_exit_2(
        ["fk", str(tmp_path / "model" / "m.xml")], capsys, "outside the model's folder"
    )


def test_an_mjcf_include_loop_is_one_line(tmp_path, capsys):
    (tmp_path / "a.xml").write_text('<mujoco><include file="b.xml"/></mujoco>')
    (tmp_path / "b.xml").write_text('<mujoco><include file="a.xml"/><worldbody/></mujoco>')
    _one_line_exit_2(["fk", str(tmp_path / "a.xml")], capsys, "loops back: a.xml -> b.xml -> a.xml")


def test_a_capsule_of_negative_radius_exits_2_in_one_line(tmp_path, capsys):
    obstacle = ["--goal", "collision", "--obstacle", "capsule:0,0,1:0,0,1.5:-0.05"]
    _one_line_exit_2(["solve", "humanoid", *obstacle], capsys, "radius must be >= 0")
    model = tmp_path / "neg.xml"
    model.write_text(
        '<mujoco><worldbody><body name="b"><joint name="j"/><geom name="g" type="capsule" '
        'fromto="0 0 0 0 0 1" size="-0.1"/></body></worldbody></mujoco>'
    )
    _one_line_exit_2(["fk", str(model)], capsys, '<geom name="g">: size="-0.1" must be >= 0')
