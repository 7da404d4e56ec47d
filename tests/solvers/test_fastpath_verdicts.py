"""The fast path accepts what the judge accepts, and never returns joints outside the limits.

- a start outside the limits, above, below or both, comes back within them: clipped on both sides
  before anything is evaluated (a start whose FK meets the goals is not certified unclipped);
- an orientation met within 0.008 rad at the start, tolerance 0.01, about the goal's z axis
  (where the old chord bound passed only τ/√2) is a success at the start, with no iteration;
- a goal of weight 0 — its residual rows are zero whatever its error — is judged by the judge:
  met, the first attempt succeeds; unmet, the solve does not claim success.
"""

from __future__ import annotations

import numpy as np
import pytest

from nlpik.figure.builtin import chain, octopus
from nlpik.goals import OrientationGoal, PoseGoal, PositionGoal
from nlpik.kinematics.fk import kinematics
from nlpik.problem.builder import build_problem
from nlpik.solvers import solve

QUIET = {"history": False}


@pytest.mark.parametrize(
    "q0", [[1.5, 0.2, 0.3], [-1.5, 0.2, 0.3], [1.5, -1.6, 0.3]], ids=["above", "below", "both"]
)
def test_a_start_outside_the_limits_comes_back_within_them(q0):
    fig = chain(3, axes="zy", limit=1.0)
    kin = kinematics(fig)
    q0 = np.array(q0)
    clipped = np.clip(q0, fig.lower, fig.upper)
    # a target met at the unclipped start: it must not be returned as it is
    pr = build_problem(fig, [PoseGoal.from_matrix("tip", kin.pose(q0, "tip"))])
    res = solve(pr, "fastpath", {**QUIET, "restarts": False}, q0=q0)
    assert np.all(res.q >= fig.lower) and np.all(res.q <= fig.upper), res.q
    # a target met at the clipped start: a success there, with no iteration
    p = pr.pack([PoseGoal.from_matrix("tip", kin.pose(clipped, "tip"))])
    res = solve(pr, "fastpath", {**QUIET, "restarts": False}, q0=q0, p=p)
    assert res.success and res.iterations == 0
    np.testing.assert_array_equal(res.q, clipped)


def test_an_orientation_within_tolerance_about_the_goal_z_axis_is_met_at_the_start():
    fig = chain(3, axes="z")
    kin = kinematics(fig)
    q0 = np.zeros(3)
    R = kin.pose(np.array([0.0, 0.0, 0.008]), "tip")[:3, :3]  # turned 0.008 rad about z
    goal = OrientationGoal("tip", tuple(R[:, 0]), tuple(R[:, 1]))
    pr = build_problem(fig, [goal], tolerances={"orientation": 0.01})
    assert pr.success(q0)  # the judge accepts the start
    res = solve(pr, "fastpath", QUIET, q0=q0)
    assert res.success and res.raw_status == "certified", res.message
    assert res.iterations == 0 and "1 attempts" in res.message


def test_a_goal_of_weight_zero_is_left_to_the_judge():
    fig = octopus(2, 4)
    kin = kinematics(fig)
    q0 = np.zeros(fig.dof)
    rng = np.random.default_rng(2)
    q_goal = q0.copy()
    q_goal[:4] = rng.uniform(-0.8, 0.8, 4)  # arm 0 only
    reach = PositionGoal("arm0_tip", tuple(kin.pose(q_goal, "arm0_tip")[:3, 3]))
    # arm 1 stays where it starts (no goal moves it): a zero-weight goal there is met
    stay = PositionGoal("arm1_tip", tuple(kin.pose(q0, "arm1_tip")[:3, 3]), weight=0.0)
    pr = build_problem(fig, [reach, stay])
    res = solve(pr, "fastpath", QUIET, q0=q0)
    assert res.success, res.message
    assert "1 attempts" in res.message
    # moved away, the zero-weight goal is unmet: no success claimed, within a short budget
    away = PositionGoal("arm1_tip", tuple(kin.pose(q0, "arm1_tip")[:3, 3] + 0.3), weight=0.0)
    res = solve(pr, "fastpath", {**QUIET, "time_limit": 0.2}, q0=q0, p=pr.pack([reach, away]))
    assert not res.success
