"""Starts of a batch: the library's limb-by-limb nearest configurations, and hashed restarts."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nlpik.batch.starts import Library, Starts, hashed_uniform
from nlpik.figure import humanoid
from nlpik.goals import random_reachable_goals
from nlpik.kinematics.fk import kinematics
from nlpik.problem.builder import build_problem

TEMPLATE = ["pose:left_hand", "position:head_top"]


@pytest.fixture(scope="module")
def setup():
    fig = humanoid()
    pr = build_problem(fig, random_reachable_goals(fig, TEMPLATE, 0)[0])
    P = np.array([pr.pack(random_reachable_goals(fig, TEMPLATE, 40 + s)[0]) for s in range(6)])
    return fig, pr, P, Library(pr, 300, 7)


def _pose_residual(T, goal) -> float:
    """|r|² of a pose goal at frame T, written here: position and the scaled axis rows."""
    cx, cy = goal.scale
    return float(
        np.sum((np.array(goal.target) - T[:3, 3]) ** 2)
        + cx**2 * np.sum((np.array(goal.x_axis) - T[:3, 0]) ** 2)
        + cy**2 * np.sum((np.array(goal.y_axis) - T[:3, 1]) ** 2)
    )


def test_each_limb_comes_from_the_configuration_nearest_its_own_goal(setup):
    fig, pr, P, lib = setup
    kin = kinematics(fig)
    hand = sorted(
        k for j in fig.chain_to("left_hand") for k in range(*fig.dof_slice(j).indices(fig.dof))
    )
    foot = sorted(
        k for j in fig.chain_to("head_top") for k in range(*fig.dof_slice(j).indices(fig.dof))
    )
    only_hand = sorted(set(hand) - set(foot))
    only_foot = sorted(set(foot) - set(hand))
    elsewhere = sorted(set(range(fig.dof)) - set(hand) - set(foot))
    got = lib.nearest(P, np.zeros(len(P), np.int64), 3)
    for i in range(len(P)):
        pose, pos = [g for g, _ in pr.goals_at(P[i])]
        d_hand = [_pose_residual(kin.pose(q, "left_hand"), pose) for q in lib.Q]
        d_foot = [np.sum((kin.pose(q, "head_top")[:3, 3] - pos.target) ** 2) for q in lib.Q]
        # approximate search (within a factor 2): the chosen one is near the true nearest
        h, f = np.argmin(d_hand), np.argmin(d_foot)
        mine_h = [
            j for j in range(len(lib.Q)) if np.array_equal(lib.Q[j][only_hand], got[i][only_hand])
        ]
        mine_f = [
            j for j in range(len(lib.Q)) if np.array_equal(lib.Q[j][only_foot], got[i][only_foot])
        ]
        assert mine_h and d_hand[mine_h[0]] <= 4 * d_hand[h] + 1e-12
        assert mine_f and d_foot[mine_f[0]] <= 4 * d_foot[f] + 1e-12
        np.testing.assert_array_equal(got[i][elsewhere], fig.rest[elsewhere])
    # the shared coordinates (the spine) come from the shorter chain's choice: the head's
    shared = sorted(set(hand) & set(foot))
    assert shared and len(foot) < len(hand)
    for i in range(len(P)):
        src = [
            j for j in range(len(lib.Q)) if np.array_equal(lib.Q[j][only_foot], got[i][only_foot])
        ][0]
        np.testing.assert_array_equal(got[i][shared], lib.Q[src][shared])


def test_a_single_goal_starts_from_its_nearest_configuration():
    fig = humanoid()
    pr = build_problem(fig, random_reachable_goals(fig, ["orientation:head_top"], 0)[0])
    P = np.array(
        [pr.pack(random_reachable_goals(fig, ["orientation:head_top"], s)[0]) for s in range(4)]
    )
    lib = Library(pr, 200, 1)
    got = lib.nearest(P, np.zeros(4, np.int64), 1)
    kin = kinematics(fig)
    for i in range(4):
        goal = pr.goals_at(P[i])[0][0]
        target = Rotation.from_matrix(
            np.column_stack([goal.x_axis, goal.y_axis, np.cross(goal.x_axis, goal.y_axis)])
        )
        angles = [
            (target.inv() * Rotation.from_matrix(kin.pose(q, "head_top")[:3, :3])).magnitude()
            for q in lib.Q
        ]
        chosen = target.inv() * Rotation.from_matrix(kin.pose(got[i], "head_top")[:3, :3])
        assert chosen.magnitude() <= 2.5 * min(angles) + 1e-9


def test_restarts_are_a_function_of_seed_target_and_attempt_only(setup):
    _, pr, P, _ = setup
    u = hashed_uniform(3, np.array([5, 5, 6]), np.array([1, 2, 1]), 4)
    assert u.shape == (3, 4) and (u >= 0).all() and (u < 1).all()
    again = hashed_uniform(3, np.array([6, 5]), np.array([1, 1]), 4)
    np.testing.assert_array_equal(again[0], u[2])
    np.testing.assert_array_equal(again[1], u[0])
    assert not np.array_equal(u[0], u[1]) and not np.array_equal(
        hashed_uniform(4, [5], [1], 4)[0], u[0]
    )
    # uniform: 20000 draws, every decile holds 10 % within 1 %
    big = hashed_uniform(0, np.arange(5000), np.ones(5000, np.int64), 4).ravel()
    counts = np.histogram(big, bins=10, range=(0, 1))[0] / big.size
    assert np.all(np.abs(counts - 0.1) < 0.01)
    st = Starts(pr, "random", seed=3)
    q = st(np.array([0, 1]), np.array([1, 1]), P[:2])
    lo, hi = st.lo, st.hi
    assert (q >= lo).all() and (q <= hi).all()
