"""Goals: each a residual r over an end-effector frame with potential P = |r|² (Zhao & Badler)."""

from __future__ import annotations

from nlpik.goals.aim import AimGoal
from nlpik.goals.base import Goal, GoalContext
from nlpik.goals.line import LineGoal
from nlpik.goals.orientation import OrientationGoal
from nlpik.goals.plane import PlaneGoal
from nlpik.goals.pose import PoseGoal
from nlpik.goals.position import PositionGoal
from nlpik.goals.posture import PostureGoal
from nlpik.goals.region import BoxRegionGoal, HalfSpaceGoal
from nlpik.measures import DEFAULT_TOLERANCES, ERROR_UNITS
from nlpik.goals.spec import GOAL_KINDS, goal_from_dict, goal_to_dict, goals_from_toml, parse_goal

__all__ = [
    "DEFAULT_TOLERANCES",
    "ERROR_UNITS",
    "GOAL_KINDS",
    "AimGoal",
    "BoxRegionGoal",
    "Goal",
    "GoalContext",
    "HalfSpaceGoal",
    "LineGoal",
    "OrientationGoal",
    "PlaneGoal",
    "PoseGoal",
    "PositionGoal",
    "PostureGoal",
    "goal_from_dict",
    "goal_to_dict",
    "goals_from_toml",
    "parse_goal",
]
