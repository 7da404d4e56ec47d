"""A URDF's default sites: its root, leaf and pure frame links; every link on request; a goal on
a link left out fails with one line saying how to ask for every link."""

from __future__ import annotations

import json

import numpy as np
import pytest
from robot_models import robot_urdf

from nlpik.cli import main
from nlpik.errors import FigureError, GoalError
from nlpik.figure.builtin import builtin_figure
from nlpik.figure.io import load_figure, sample_path
from nlpik.figure.urdf import load_urdf
from nlpik.goals import PositionGoal
from nlpik.kinematics import kinematics

# base -(revolute)- arm -(revolute)- wrist -(fixed)- flange (a pure frame) -(fixed)- tool (leaf)
#                                    wrist -(fixed)- camera (a body: it has a visual; a leaf)
#                                    wrist -(fixed)- bracket (a body with a child) -(revolute)- tip
ROBOT = """<robot name="r">
  <link name="base"/><link name="arm"><inertial><mass value="1"/></inertial></link>
  <link name="wrist"/><link name="flange"/><link name="tool"/>
  <link name="camera"><visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual></link>
  <link name="bracket"><collision><geometry><sphere radius="0.1"/></geometry></collision></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2"/></joint>
  <joint name="j2" type="revolute"><parent link="arm"/><child link="wrist"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2"/></joint>
  <joint name="to_flange" type="fixed"><parent link="wrist"/><child link="flange"/>
    <origin xyz="0.1 0 0"/></joint>
  <joint name="to_tool" type="fixed"><parent link="flange"/><child link="tool"/>
    <origin xyz="0.05 0 0"/></joint>
  <joint name="to_camera" type="fixed"><parent link="wrist"/><child link="camera"/>
    <origin xyz="0 0 0.1"/></joint>
  <joint name="to_bracket" type="fixed"><parent link="wrist"/><child link="bracket"/>
    <origin xyz="0 0.1 0"/></joint>
  <joint name="j3" type="revolute"><parent link="bracket"/><child link="tip"/>
    <origin xyz="0 0.1 0"/><axis xyz="1 0 0"/><limit lower="-2" upper="2"/></joint>
</robot>"""


def test_default_sites_are_the_root_the_leaves_and_the_pure_frames():
    fig = load_urdf(ROBOT)
    # not arm/wrist (moving bodies with children) nor bracket (a fixed body with a child)
    assert [s.name for s in fig.sites] == ["base", "flange", "tool", "camera", "tip"]
    assert fig.meta["links_not_sites"] == ("arm", "wrist", "bracket")
    every = load_urdf(ROBOT, all_links=True)
    assert [s.name for s in every.sites] == [
        "base", "arm", "wrist", "flange", "tool", "camera", "bracket", "tip"
    ]  # fmt: skip
    assert every.meta["links_not_sites"] == ()
    # the same frames either way: FK of the default sites equals FK of those sites of every link
    for q in fig.random_q(3, n=5):
        for s in fig.sites:
            np.testing.assert_allclose(
                kinematics(fig).pose(q, s.name), kinematics(every).pose(q, s.name), atol=1e-15
            )


@pytest.mark.parametrize(
    ("robot", "sites"),
    [  # read off the files: their root link, leaf links and fixed-joint frames without geometry
        ("ur_description/urdf/ur5_robot.urdf", ["world", "ee_link", "base", "tool0"]),
        (
            "solo_description/robots/solo12.urdf",
            ["base_link", "FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"],
        ),
    ],
)
def test_real_robots_default_to_their_ends_and_frames(robot, sites):
    fig = load_figure(robot_urdf(robot))
    assert sorted(s.name for s in fig.sites) == sorted(sites)
    assert len(load_figure(robot_urdf(robot), all_links=True).sites) > len(sites)


def test_a_goal_on_a_link_left_out_says_how_to_ask_for_every_link():
    fig = builtin_figure("panda")
    with pytest.raises(GoalError) as err:
        PositionGoal("panda_link4", (0.3, 0.0, 0.5)).check(fig)
    msg = str(err.value)
    assert "\n" not in msg and "'panda_link4': it is a link" in msg and "--all-links" in msg
    assert "'panda_hand_tcp'" in msg  # the sites there are
    # a misspelt name is still a misspelt name
    with pytest.raises(FigureError, match=r"no site 'panda_hnd_tcp' \(did you mean"):
        fig.site("panda_hnd_tcp")
    PositionGoal("panda_link4", (0.3, 0.0, 0.5)).check(builtin_figure("panda", all_links=True))


def test_cli_all_links(capsys, tmp_path):
    path = tmp_path / "r.urdf"
    path.write_text(ROBOT)
    assert main(["solve", str(path), "--goal", "position:wrist:0.3,0,0.2", "--json"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--all-links" in err[0], err
    assert main(["solve", str(path), "--all-links", "--goal", "position:wrist:0,0.4,0"]) == 0
    capsys.readouterr()
    assert main(["figures", str(path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [s["name"] for s in doc["sites"]] == ["base", "flange", "tool", "camera", "tip"]
    assert doc["links_not_sites"] == ["arm", "wrist", "bracket"]
    assert main(["fk", str(path), "--all-links", "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["sites"]) == 8
    assert main(["fk", "humanoid", "--all-links"]) == 2
    err = capsys.readouterr().err
    assert "takes no all_links" in err and "URDF" in err


def test_all_links_is_a_urdf_load_option():
    src = robot_urdf("ur_description/urdf/ur5_robot.urdf")
    assert "wrist_3_link" in load_figure(src, all_links=True).site_index
    with pytest.raises(FigureError, match="all_links must be true or false"):
        load_figure(src, all_links="yes")
    with pytest.raises(FigureError, match="takes no option 'all_links'"):
        load_figure(sample_path("walk.bvh"), all_links=True)
