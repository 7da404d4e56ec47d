"""Hard orientation and pose goals: their redundant rows are bands, so IPOPT accepts them."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nlpik.figure import panda
from nlpik.goals import random_reachable_goals
from nlpik.goals.orientation import MIN_ORIENTATION_BAND
from nlpik.kinematics import kinematics
from nlpik.problem import build_problem
from nlpik.solvers import solve


@pytest.fixture(scope="module")
def arm():
    return panda()


def test_hard_pose_rows_are_exact_for_position_and_banded_for_orientation(arm):
    goals, _ = random_reachable_goals(arm, ["pose:panda_hand_tcp"], 0)
    problem = build_problem(arm, constraints=goals)
    assert problem.n_g == 9
    np.testing.assert_array_equal(problem.ubg[:3], 0.0)
    np.testing.assert_array_equal(problem.ubg[3:], MIN_ORIENTATION_BAND)
    np.testing.assert_array_equal(problem.lbg[3:], -MIN_ORIENTATION_BAND)


@pytest.mark.parametrize("seed", range(4))
def test_hard_pose_is_met_from_a_nearby_start(arm, seed):
    goals, q_true = random_reachable_goals(arm, ["pose:panda_hand_tcp"], seed)
    problem = build_problem(arm, constraints=goals)
    result = solve(
        problem, "ipopt", {"max_iter": 300}, q0=np.clip(q_true + 0.05, arm.lower, arm.upper)
    )
    assert result.raw_status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    T = kinematics(arm).pose(result.q, "panda_hand_tcp")
    g = goals[0]
    assert np.linalg.norm(T[:3, 3] - g.target) < 1e-6
    R_goal = np.column_stack([g.x_axis, g.y_axis, np.cross(g.x_axis, g.y_axis)])
    angle = (Rotation.from_matrix(R_goal).inv() * Rotation.from_matrix(T[:3, :3])).magnitude()
    assert angle < 1e-6
