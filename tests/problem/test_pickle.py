"""Compiled state has one owner: figures, kinematics and problems pickle after use (to a process
or Dask worker), problems are frozen, and the copy on the other side solves alike."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

from nlpik.figure import humanoid
from nlpik.goals import AimGoal, PoseGoal, PositionGoal
from nlpik.kinematics import kinematics
from nlpik.problem import build_problem
from nlpik.solvers import solve


@pytest.fixture(scope="module")
def solved():
    fig = humanoid()
    goals = [
        PoseGoal.from_quat("right_hand", (0.35, -0.25, 1.25), (1, 0, 0, 0)),
        PositionGoal("left_hand", (0.30, 0.30, 1.10)),
        AimGoal("eyes", (2.0, 0.0, 1.6)),
    ]
    problem = build_problem(fig, goals, constraints=[PositionGoal("left_foot", (0.1, 0.1, 0.05))])
    kinematics(fig).joint_axes()
    results = {name: solve(problem, name) for name in ("ipopt", "nlopt-slsqp")}
    return fig, problem, results


def test_a_figure_pickles_after_its_kinematics_and_a_solve(solved):
    fig, _, _ = solved
    back = pickle.loads(pickle.dumps(fig))
    assert back == fig and back is not fig
    q = fig.random_q(3)
    np.testing.assert_array_equal(kinematics(back).sites(q)[0], kinematics(fig).sites(q)[0])


def test_kinematics_pickle_as_their_figure(solved):
    fig, _, _ = solved
    back = pickle.loads(pickle.dumps(kinematics(fig)))
    q = fig.random_q(4)
    np.testing.assert_allclose(
        back.pose(q, "right_hand"), kinematics(fig).pose(q, "right_hand"), atol=0
    )


def test_a_problem_pickles_after_solving_and_solves_alike(solved):
    _, problem, results = solved
    back = pickle.loads(pickle.dumps(problem))
    np.testing.assert_array_equal(back.p0, problem.p0)
    np.testing.assert_array_equal(back.lbg, problem.lbg)
    assert back.describe().split(", built")[0] == problem.describe().split(", built")[0]
    again = solve(back, "nlopt-slsqp")  # deterministic: the same iterates
    first = results["nlopt-slsqp"]
    assert again.iterations == first.iterations and again.success == first.success
    np.testing.assert_allclose(again.q, first.q, atol=1e-12)


def test_a_problem_is_frozen_with_read_only_bounds(solved):
    _, problem, _ = solved
    with pytest.raises(dataclasses.FrozenInstanceError):
        problem.lbx = np.zeros(problem.dof)
    for a in (problem.lbx, problem.ubx, problem.lbg, problem.ubg, problem.p0):
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 1.0
