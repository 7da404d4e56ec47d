"""Goals from plain data: dict/TOML tables (round trip through TOML text) and inline
``kind:site:...`` strings."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nlpik.collision.obstacles import Obstacle
from nlpik.errors import GoalError
from nlpik.goals import (
    GOAL_KINDS,
    AimGoal,
    BoxRegionGoal,
    CenterOfMassGoal,
    CollisionGoal,
    HalfSpaceGoal,
    LineGoal,
    OrientationGoal,
    PlaneGoal,
    PoseGoal,
    PositionGoal,
    PostureGoal,
    RelativeGoal,
    SupportGoal,
    goal_from_dict,
    goal_to_dict,
    goals_from_toml,
    parse_goal,
)

Q = (0.5, 0.5, -0.5, 0.5)  # a unit quaternion (w, x, y, z): a 120° turn
R_Q = Rotation.from_quat(Q, scalar_first=True).as_matrix()


def one_of_each() -> list:
    """A goal of every kind, with non-default weights and settings."""
    return [
        PositionGoal("tip", (0.1, -0.25, 1e-3), 2.0),
        OrientationGoal("tip", tuple(R_Q[:, 0]), tuple(R_Q[:, 1]), 0.5, (0.3, 0.7)),
        PoseGoal(
            "left_hand", (0.3, 0.2, 1.1), tuple(R_Q[:, 0]), tuple(R_Q[:, 1]), 1.5, (0.25, 0.5)
        ),
        AimGoal("eyes", (2.0, 0.0, 1.6), 3.0, (0.0, 0.0, 1.0)),
        LineGoal("mid", (0.0, 0.1, 0.2), (1.0, 2.0, 2.0), 0.1),
        PlaneGoal("mid", (0.0, 0.0, 0.5), (0.0, 0.0, 1.0)),
        HalfSpaceGoal("tip", (0.0, 0.0, 0.0), (0.0, -1.0, 0.0), 4.0),
        BoxRegionGoal("tip", (-0.1, -0.2, -0.3), (0.1, 0.2, 0.3)),
        PostureGoal((0.0, 0.1, -0.2), (1.0, 2.0, 0.5), 0.01),
        CenterOfMassGoal((0.1, 0.0, 0.9), horizontal=True, weight=2.0),
        SupportGoal(("left_foot", "right_foot", "left_toe_tip"), 0.02, 5.0),
        CollisionGoal(
            0.01,
            (
                Obstacle("sphere", (0.3, 0.0, 1.0, 0.1)),
                Obstacle("box", (0.5, 0.0, 0.8, 0.1, 0.2, 0.3, 1.0, 0.0, 0.0, 0.0)),
                Obstacle("halfspace", (0.0, 0.0, 1.0, 0.0)),
            ),
            exclude=(("left_hand", "pelvis"), "head"),
        ),
        RelativeGoal("right_hand", PositionGoal("left_hand", (0.0, 0.3, 0.0)), 3.0),
    ]


# ---- a small TOML writer for the tests (tomllib only reads) ----------------------------------
def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    return repr(float(v))


def to_toml(tables: list[dict]) -> str:
    return "\n".join(
        "[[goal]]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in t.items()) for t in tables
    )


# ---- dicts and TOML --------------------------------------------------------------------------
def test_every_kind_has_a_dict_form():
    assert {g.kind for g in one_of_each()} == set(GOAL_KINDS)


@pytest.mark.parametrize("goal", one_of_each(), ids=lambda g: g.kind)
def test_goal_to_dict_and_back_is_identity(goal):
    d = goal_to_dict(goal)
    assert d["kind"] == goal.kind
    back, hard = goal_from_dict(d)
    assert back == goal and hard is False
    back, hard = goal_from_dict(goal_to_dict(goal, hard=True))
    assert back == goal and hard is True


def test_goals_round_trip_through_toml_text(tmp_path):
    goals = one_of_each()
    hard = [False, True, False, False, True, False, True, False, False, True, True, True, False]
    path = tmp_path / "goals.toml"
    path.write_text(
        "# goals\n" + to_toml([goal_to_dict(g, h) for g, h in zip(goals, hard, strict=True)])
    )
    soft_back, hard_back = goals_from_toml(path)
    assert soft_back == [g for g, h in zip(goals, hard, strict=True) if not h]
    assert hard_back == [g for g, h in zip(goals, hard, strict=True) if h]


def test_toml_written_by_hand_with_quaternions(tmp_path):
    path = tmp_path / "g.toml"
    path.write_text(
        '[[goal]]\nkind = "pose"\nsite = "right_hand"\ntarget = [0.3, -0.2, 1.1]\n'
        "quat = [0.5, 0.5, -0.5, 0.5]\nweight = 2.0\n\n"
        '[[goal]]\nkind = "orientation"\nsite = "eyes"\nquat = [1, 0, 0, 0]\nhard = true\n'
        'scale = [0.2, 0.2]\n\n[[goal]]\nkind = "position"\nsite = "tip"\ntarget = [1, 2, 3]\n'
    )
    soft, hard = goals_from_toml(path)
    pose, pos = soft
    np.testing.assert_allclose(pose.x_axis, R_Q[:, 0], atol=1e-15)
    np.testing.assert_allclose(pose.y_axis, R_Q[:, 1], atol=1e-15)
    assert pose.target == (0.3, -0.2, 1.1) and pose.weight == 2.0 and pose.site == "right_hand"
    assert pos == PositionGoal("tip", (1.0, 2.0, 3.0))
    assert hard == [OrientationGoal("eyes", (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), 1.0, (0.2, 0.2))]


def test_toml_errors_name_the_file_and_the_table(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(
        '[[goal]]\nkind = "position"\nsite = "tip"\ntarget = [0, 0, 0]\n\n'
        '[[goal]]\nkind = "position"\nsite = "tip"\ntarget = [0, 0]\n'
    )
    with pytest.raises(GoalError, match=r"bad\.toml: goal\[1\].*target must have 3 numbers; got 2"):
        goals_from_toml(path)
    path.write_text("[figure]\nname = 'x'\n")
    with pytest.raises(GoalError, match=r"bad\.toml: no \[\[goal\]\] tables"):
        goals_from_toml(path)
    path.write_text("[[goal]\nkind = ")
    with pytest.raises(GoalError, match=r"bad\.toml: cannot read goals"):
        goals_from_toml(path)
    with pytest.raises(GoalError, match="cannot read goals"):
        goals_from_toml(tmp_path / "missing.toml")


def test_dict_errors_name_the_key_and_the_valid_choices():
    with pytest.raises(
        GoalError, match=r"goal\.kind: unknown goal kind 'pos'; valid kinds: 'position'.*'posture'"
    ):
        goal_from_dict({"kind": "pos", "site": "tip"})
    with pytest.raises(
        GoalError, match=r"unknown key\(s\) \['targte'\] for a position goal; valid: .*'target'"
    ):
        goal_from_dict({"kind": "position", "site": "tip", "targte": [0, 0, 0]})
    with pytest.raises(GoalError, match=r"a position goal needs \['site', 'target'\]"):
        goal_from_dict({"kind": "position"})
    with pytest.raises(GoalError, match="'quat' applies to orientation and pose goals, not aim"):
        goal_from_dict({"kind": "aim", "site": "eyes", "target": [1, 0, 0], "quat": [1, 0, 0, 0]})
    with pytest.raises(GoalError, match="a goal must be a table; got list"):
        goal_from_dict([1, 2])
    with pytest.raises(
        GoalError, match=r"goal\[3\]: position:tip: weight must be finite and >= 0; got -1"
    ):
        goal_from_dict(
            {"kind": "position", "site": "tip", "target": [0, 0, 0], "weight": -1}, where="goal[3]"
        )


def test_dict_with_both_quaternion_and_axes_is_an_error():
    with pytest.raises(GoalError, match="either a quaternion or x_axis/y_axis, not both"):
        goal_from_dict(
            {
                "kind": "orientation",
                "site": "tip",
                "quat": [1, 0, 0, 0],
                "x_axis": [1, 0, 0],
                "y_axis": [0, 1, 0],
            }
        )


def test_dict_hard_flag_must_be_a_boolean():
    with pytest.raises(GoalError, match="hard must be true or false; got 'false'"):
        goal_from_dict({"kind": "position", "site": "tip", "target": [0, 0, 0], "hard": "false"})


# ---- inline strings --------------------------------------------------------------------------
def test_inline_position_weight_and_hard():
    assert parse_goal("position:tip:0.1,-2,3e-1") == (PositionGoal("tip", (0.1, -2.0, 0.3)), False)
    assert parse_goal("position:tip:1,0,0@2.5") == (
        PositionGoal("tip", (1.0, 0.0, 0.0), 2.5),
        False,
    )
    assert parse_goal("position:tip:1,0,0!") == (PositionGoal("tip", (1.0, 0.0, 0.0)), True)
    assert parse_goal("  position:tip:1,0,0@0.5!  ") == (
        PositionGoal("tip", (1.0, 0.0, 0.0), 0.5),
        True,
    )


def test_inline_orientation_and_pose_quaternions_match_scipy():
    ori, hard = parse_goal("orientation:eyes:0.5,0.5,-0.5,0.5")
    assert isinstance(ori, OrientationGoal) and not hard
    np.testing.assert_allclose(ori.x_axis, R_Q[:, 0], atol=1e-15)
    np.testing.assert_allclose(ori.y_axis, R_Q[:, 1], atol=1e-15)
    pose, hard = parse_goal("pose:right_hand:0.3,0.2,1:0.5,0.5,-0.5,0.5@3!")
    assert isinstance(pose, PoseGoal) and hard and pose.weight == 3.0
    assert pose.target == (0.3, 0.2, 1.0) and pose.site == "right_hand"
    np.testing.assert_allclose(pose.x_axis, R_Q[:, 0], atol=1e-15)
    np.testing.assert_allclose(pose.y_axis, R_Q[:, 1], atol=1e-15)
    # a quaternion a little off unit length is normalised (here to a 90° turn about z)
    q = np.array([1.0, 0.0, 0.0, 1.0]) / math.sqrt(2) * 1.0001
    ori, _ = parse_goal("orientation:tip:" + ",".join(repr(float(x)) for x in q))
    np.testing.assert_allclose(ori.x_axis, (0, 1, 0), atol=1e-12)
    np.testing.assert_allclose(ori.y_axis, (-1, 0, 0), atol=1e-12)


def test_inline_aim_line_plane_halfspace_box():
    assert parse_goal("aim:eyes:2,0,1.6")[0] == AimGoal("eyes", (2.0, 0.0, 1.6))
    line = parse_goal("line:mid:0,0.1,0.2:0,0,2")[0]
    assert line == LineGoal("mid", (0.0, 0.1, 0.2), (0.0, 0.0, 1.0))  # direction normalised
    assert parse_goal("plane:mid:0,0,0.5:0,0,1@2")[0] == PlaneGoal(
        "mid", (0.0, 0.0, 0.5), (0.0, 0.0, 1.0), 2.0
    )
    hs, hard = parse_goal("halfspace:tip:0,0,0:0,-3,0!")
    assert hs == HalfSpaceGoal("tip", (0.0, 0.0, 0.0), (0.0, -1.0, 0.0)) and hard
    assert parse_goal("box:tip:-1,-1,0:1,1,2")[0] == BoxRegionGoal(
        "tip", (-1.0, -1.0, 0.0), (1.0, 1.0, 2.0)
    )


@pytest.mark.parametrize(
    "spec,message",
    [
        (
            "teleport:tip:1,2,3",
            r"unknown kind 'teleport'; inline forms: position:SITE:x,y,z; .*box:SITE",
        ),
        ("posture:0,0,0", r"unknown kind 'posture'"),
        ("position:tip", r"expected the form position:SITE:x,y,z"),
        ("position:tip:1,2,3:4", r"expected the form position:SITE:x,y,z"),
        ("pose:tip:1,2,3", r"expected the form pose:SITE:x,y,z:qw,qx,qy,qz"),
        ("position:tip:1,2", r"x,y,z needs 3 numbers; got 2"),
        ("position:tip:1,two,3", r"x,y,z must be comma-separated numbers; got '1,two,3'"),
        ("position:tip:1,nan,3", r"x,y,z must be finite"),
        ("aim:eyes:inf,0,0", r"x,y,z must be finite"),
        ("orientation:tip:1,0,0", r"quaternion needs 4 numbers; got 3"),
        ("orientation:tip:2,0,0,0", r"quaternion must be unit length"),
        ("line:tip:0,0,0:0,0,0", r"direction must be a non-zero direction"),
        ("box:tip:1,1,1:0,0,0", r"lower corner .* must be <= upper corner"),
        ("position:tip:1,2,3@heavy", r"weight must be comma-separated numbers"),
        ("position:tip:1,2,3@-2", r"weight must be finite and >= 0; got -2"),
        ("position::1,2,3", r"site must be a site name"),
    ],
)
def test_malformed_inline_goals_raise_clear_errors(spec, message):
    with pytest.raises(GoalError, match=message):
        parse_goal(spec)


def test_a_per_goal_tolerance_key_is_refused_not_dropped():
    from nlpik.errors import GoalError
    from nlpik.goals.spec import goal_from_dict

    with pytest.raises(GoalError, match=r"unknown key\(s\) \['tolerance'\]"):
        goal_from_dict({"kind": "position", "site": "tip", "target": [0, 0, 1], "tolerance": 1e-4})
