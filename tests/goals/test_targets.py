"""Goal generators: seeded reachable goals met exactly by their generating θ, and unreachable goals
that no pose can meet (beyond the sum of link lengths, or in conflict with a partner)."""

from __future__ import annotations

import numpy as np
import pytest
from problem.problem_helpers import ipopt

from nlpik.errors import GoalError
from nlpik.goals import (
    AimGoal,
    PlaneGoal,
    PositionGoal,
    PostureGoal,
    random_reachable_goals,
    unreachable_goals,
)
from nlpik.kinematics import kinematics
from nlpik.problem import build_problem

SITE_KINDS = ("position", "orientation", "pose", "aim", "line", "plane", "halfspace", "box")
HUMAN_TEMPLATE = [
    "pose:left_hand",
    "position:right_hand",
    {"kind": "aim", "site": "eyes"},
    {"kind": "line", "site": "left_foot", "weight": 2.0},
    "plane:right_foot",
    "halfspace:pelvis",
    {"kind": "box", "site": "head_top", "half_size": 0.1},
    {"kind": "orientation", "site": "chest"},
]


def test_same_seed_same_goals_and_joints(human):
    g1, q1 = random_reachable_goals(human, HUMAN_TEMPLATE, 42)
    g2, q2 = random_reachable_goals(human, HUMAN_TEMPLATE, 42)
    g3, q3 = random_reachable_goals(human, HUMAN_TEMPLATE, 43)
    assert g1 == g2 and np.array_equal(q1, q2)
    assert g1 != g3 and not np.array_equal(q1, q3)
    # a Generator is used as given: two draws from one stream differ, a fresh stream repeats
    rng = np.random.default_rng(42)
    a, _ = random_reachable_goals(human, HUMAN_TEMPLATE, rng)
    b, _ = random_reachable_goals(human, HUMAN_TEMPLATE, rng)
    assert a == g1 and b != a


def test_generating_joints_are_within_the_limits(human):
    for seed in range(5):
        _, q = random_reachable_goals(human, HUMAN_TEMPLATE, seed)
        assert np.all(q >= human.lower) and np.all(q <= human.upper)


@pytest.mark.parametrize("kind", SITE_KINDS)
def test_generating_joints_meet_every_goal_exactly(chain5, kind):
    for seed in range(3):
        goals, q = random_reachable_goals(chain5, [f"{kind}:tip", f"{kind}:mid"], seed)
        assert [g.kind for g in goals] == [kind, kind]
        problem = build_problem(chain5, goals)
        assert float(problem.f_fn(q, problem.p0)) == pytest.approx(0.0, abs=1e-24)
        for errs in problem.goal_errors(q):
            assert all(v < 1e-9 for v in errs.values())
        assert problem.success(q)
        # and not at another pose (one-sided goals may still hold there, so only the equalities)
        if kind not in ("halfspace", "box"):
            assert float(problem.f_fn(q + 0.05, problem.p0)) > 1e-8


def test_generated_humanoid_goals_hold_at_their_joints_on_every_site(human):
    goals, q = random_reachable_goals(human, HUMAN_TEMPLATE, 7)
    P, R = kinematics(human).sites(q)
    pose = goals[0]
    i = human.site_index["left_hand"]
    np.testing.assert_allclose(pose.target, P[i], atol=1e-15)
    np.testing.assert_allclose(pose.x_axis, R[i][:, 0], atol=1e-15)
    aim = goals[2]
    k = human.site_index["eyes"]
    d = np.array(aim.target) - P[k]
    assert np.linalg.norm(np.cross(R[k] @ np.array(aim.axis), d)) < 1e-12 and R[k][:, 0] @ d > 0
    assert goals[3].weight == 2.0
    box = goals[6]
    np.testing.assert_allclose(np.subtract(box.upper, box.lower), 0.2, rtol=1e-12)
    problem = build_problem(human, goals)
    assert float(problem.f_fn(q, problem.p0)) < 1e-24 and problem.success(q)


def test_posture_in_a_template_pulls_toward_rest(chain5):
    goals, _q = random_reachable_goals(
        chain5, ["position:tip", {"kind": "posture", "stiffness": 3.0}], 1
    )
    assert goals[1] == PostureGoal(tuple(chain5.rest), 3.0)


def test_given_joints_are_used(chain5):
    q = np.array([0.1, -0.2, 0.3, 0.4, -0.5])
    goals, q_out = random_reachable_goals(chain5, ["position:tip"], 0, q=q)
    assert np.array_equal(q_out, q)
    np.testing.assert_allclose(goals[0].target, kinematics(chain5).sites(q)[0][2], atol=1e-15)


@pytest.mark.parametrize(
    "template,message",
    [
        (["teleport:tip"], r"goal template \[0\]: unknown kind 'teleport'; valid: 'position'"),
        (["position"], r"goal template \[0\]: a position goal needs a site"),
        ([{"kind": "aim"}], r"a aim goal needs a site"),
        ([], r"goal template is empty"),
        (
            ["position:hand"],
            r"figure 'chain-5' has no site 'hand'; valid sites: 'base', 'mid', 'tip'",
        ),
    ],
)
def test_bad_templates_are_goal_errors(chain5, template, message):
    with pytest.raises(GoalError, match=message):
        random_reachable_goals(chain5, template, 0)


# ---- unreachable: beyond reach ----------------------------------------------------------------
def _sum_of_link_lengths(fig, site: str) -> tuple[np.ndarray, float]:
    """(the first moving joint's position, the sum of the segment lengths from it to ``site``),
    walked from the joint definitions by hand."""
    path, parent = [], fig.site(site).parent
    while parent is not None:
        path.append(fig.joint(parent))
        parent = fig.joint(parent).parent
    path.reverse()
    first = next(i for i, j in enumerate(path) if j.dof > 0)
    base = np.zeros(3)
    for j in path[: first + 1]:  # fixed joints before the first moving one do not rotate here
        base = base + np.asarray(j.origin_xyz)
    lengths = [np.linalg.norm(j.origin_xyz) for j in path[first + 1 :]] + [
        np.linalg.norm(fig.site(site).xyz)
    ]
    return base, float(sum(lengths))


@pytest.mark.parametrize("n", [5, 7])
def test_beyond_targets_are_farther_than_the_chain_is_long(n, chain5, chain7):
    fig = {5: chain5, 7: chain7}[n]
    goals = unreachable_goals(fig, ["position:tip", "pose:tip", "position:mid"], 3, factor=1.5)
    for g, full in zip(
        goals, (1.0, 1.0, 1.0 / n * (n // 2 + 1)), strict=True
    ):  # links of 1/n m; mid is after joint n//2
        assert np.linalg.norm(g.target) == pytest.approx(1.5 * full, rel=1e-12)
    # no sampled pose gets within (factor − 1) × length of a target
    P, _ = kinematics(fig).sites(fig.random_q(0, n=4000))
    for g, s in zip(goals, ("tip", "tip", "mid"), strict=True):
        assert np.min(np.linalg.norm(P[:, fig.site_index[s]] - g.target, axis=1)) > 0.49 * (
            1.0 if s == "tip" else (n // 2 + 1) / n
        )


def test_beyond_targets_on_a_tree_exceed_the_sum_of_its_segments(human):
    goals = unreachable_goals(human, ["position:left_hand", "pose:right_foot"], 5, factor=1.2)
    for g in goals:
        base, length = _sum_of_link_lengths(human, g.site)
        assert np.linalg.norm(np.array(g.target) - base) == pytest.approx(1.2 * length, rel=1e-12)
        P, _ = kinematics(human).sites(human.random_q(1, n=2000))
        dist = np.linalg.norm(P[:, human.site_index[g.site]] - base, axis=1)
        assert dist.max() <= length  # the bound holds for every sampled pose


def test_beyond_moves_lines_planes_halfspaces_and_boxes_out_of_reach(chain5):
    base, length = np.zeros(3), 1.0
    goals = unreachable_goals(
        chain5, ["line:tip", "plane:tip", "halfspace:tip", "box:tip", "aim:mid"], 8
    )
    line, plane, half, box, aim = goals
    # the nearest point of each set to the base is 1.5 m away: farther than the chain is long
    a, u = np.array(line.point), np.array(line.direction)
    assert np.linalg.norm(np.cross(base - a, u)) == pytest.approx(1.5 * length, rel=1e-12)
    assert abs(np.array(plane.normal) @ (base - np.array(plane.point))) == pytest.approx(
        1.5 * length, rel=1e-12
    )
    s = np.array(half.normal) @ (base - np.array(half.point))  # > 0: the base is outside by 1.5 m
    assert s == pytest.approx(1.5 * length, rel=1e-12)
    assert np.linalg.norm(base - np.clip(base, box.lower, box.upper)) >= 1.5 * length - 1e-12
    assert isinstance(aim, AimGoal)  # an aim has no place to move: kept as the random pose gives it
    # and the solver confirms: the best pose leaves every goal at least 0.5 m short
    for g in goals[:4]:
        problem = build_problem(chain5, [g])
        _, f = ipopt(problem, np.full(5, 0.1))
        assert f >= g.weight * 0.5**2 - 1e-9


def test_beyond_needs_a_goal_with_a_place(chain5):
    with pytest.raises(
        GoalError, match=r"no goal of the template has a place in space.*use mode='conflict'"
    ):
        unreachable_goals(chain5, ["orientation:tip", "aim:mid"], 0)
    with pytest.raises(GoalError, match=r"factor must be > 1"):
        unreachable_goals(chain5, ["position:tip"], 0, factor=1.0)
    with pytest.raises(GoalError, match=r"mode must be 'beyond' or 'conflict'; got 'far'"):
        unreachable_goals(chain5, ["position:tip"], 0, mode="far")


def test_unreachable_goals_are_reproducible_by_seed(chain5):
    for mode in ("beyond", "conflict"):
        a = unreachable_goals(chain5, ["pose:tip", "plane:mid"], 9, mode=mode)
        assert a == unreachable_goals(chain5, ["pose:tip", "plane:mid"], 9, mode=mode)
        assert a != unreachable_goals(chain5, ["pose:tip", "plane:mid"], 10, mode=mode)


# ---- unreachable: conflicting pairs -----------------------------------------------------------
def _lower_bound(a, b) -> float:
    """A closed-form lower bound on w_a P_a + w_b P_b over every frame, for a conflicting pair."""
    w = min(a.weight, b.weight)
    if a.kind == "position":  # |t_a − p|² + |t_b − p|² >= |t_a − t_b|² / 2
        return w * np.sum(np.subtract(a.target, b.target) ** 2) / 2
    if a.kind in ("plane", "halfspace"):  # two parallel sets `gap` apart along the normal
        gap = abs(np.array(a.normal) @ np.subtract(b.point, a.point))
        return w * gap**2 / 2
    if a.kind == "box":  # two boxes separated along x
        gap = max(b.lower[0] - a.upper[0], a.lower[0] - b.upper[0])
        return w * gap**2 / 2
    if (
        a.kind == "aim"
    ):  # perpendicular axes at one target: |a − d|² + |b − d|² = 4 − 2 d·(a + b) >= 4 − 2√2
        return w * (4 - 2 * np.sqrt(2))
    raise AssertionError(a.kind)


@pytest.mark.parametrize("kind", ["position", "plane", "halfspace", "box", "aim"])
def test_conflicting_pairs_cannot_both_hold(chain5, kind):
    goals = unreachable_goals(chain5, [f"{kind}:tip"], 12, mode="conflict")
    assert len(goals) == 2 and goals[0].site == goals[1].site == "tip"
    bound = _lower_bound(*goals)
    assert bound > 1e-4
    problem = build_problem(chain5, goals)
    f = [float(problem.f_fn(q, problem.p0)) for q in chain5.random_q(0, n=200)]
    assert min(f) >= bound - 1e-12
    _, f_best = ipopt(problem, np.full(5, 0.1))
    assert f_best >= bound - 1e-9


def test_conflict_pairs_every_template_goal_in_order(human):
    template = ["pose:left_hand", "plane:right_foot", "orientation:eyes", "line:pelvis"]
    goals = unreachable_goals(human, template, 2, mode="conflict")
    assert [g.name for g in goals] == [
        "pose:left_hand",
        "pose:left_hand",
        "plane:right_foot",
        "plane:right_foot",
        "orientation:eyes",
        "orientation:eyes",
        "line:pelvis",
        "line:pelvis",
    ]
    first, _ = random_reachable_goals(human, template, np.random.default_rng(2))
    assert goals[0::2] == first  # the first of each pair is the reachable goal of the same seed
    for a, b in zip(goals[0::2], goals[1::2], strict=True):
        assert a != b
    plane_a, plane_b = goals[2], goals[3]
    # parallel: no common point
    assert isinstance(plane_b, PlaneGoal) and plane_b.normal == plane_a.normal
    assert isinstance(goals[0], type(goals[1])) and not isinstance(goals[0], PositionGoal)
