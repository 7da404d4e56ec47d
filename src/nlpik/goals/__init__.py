"""Goals: each a residual r over an end-effector frame with potential P = |r|² (Zhao & Badler).

One module per goal kind, each registering its class (:mod:`nlpik.goals.registry`); importing
this package imports them all.  A new kind is one new module plus its import here.
"""

from __future__ import annotations

# The goal kinds, each registering itself, in the order they are listed (messages, docs).  A new
# kind is one module plus its name here.
# isort: off
from nlpik.goals import position, orientation, pose, aim, line, plane, region, posture  # noqa: F401
from nlpik.goals import com, support, collision, relative  # noqa: F401

# isort: on
from nlpik.goals.aim import AimGoal
from nlpik.goals.base import Goal, GoalContext
from nlpik.goals.collision import CollisionGoal
from nlpik.goals.com import CenterOfMassGoal
from nlpik.goals.line import LineGoal
from nlpik.goals.orientation import OrientationGoal
from nlpik.goals.plane import PlaneGoal
from nlpik.goals.pose import PoseGoal
from nlpik.goals.position import PositionGoal
from nlpik.goals.posture import PostureGoal
from nlpik.goals.region import BoxRegionGoal, HalfSpaceGoal
from nlpik.goals.registry import GOAL_KINDS, goal_kind, register_goal
from nlpik.goals.relative import RelativeGoal
from nlpik.goals.spec import goal_from_dict, goal_to_dict, goals_from_toml, inline_forms, parse_goal
from nlpik.goals.support import SupportGoal
from nlpik.goals.targets import goal_structure, random_reachable_goals, reach, unreachable_goals
from nlpik.measures import DEFAULT_TOLERANCES, ERROR_UNITS

__all__ = [
    "DEFAULT_TOLERANCES",
    "ERROR_UNITS",
    "GOAL_KINDS",
    "AimGoal",
    "BoxRegionGoal",
    "CenterOfMassGoal",
    "CollisionGoal",
    "Goal",
    "GoalContext",
    "HalfSpaceGoal",
    "LineGoal",
    "OrientationGoal",
    "PlaneGoal",
    "PoseGoal",
    "PositionGoal",
    "PostureGoal",
    "RelativeGoal",
    "SupportGoal",
    "goal_from_dict",
    "goal_kind",
    "goal_structure",
    "goal_to_dict",
    "goals_from_toml",
    "inline_forms",
    "parse_goal",
    "random_reachable_goals",
    "reach",
    "register_goal",
    "unreachable_goals",
]
