"""The problem builder: an inspectable NLP whose Functions agree with finite differences, whose
parameters carry the targets, and which refuses bad input before anything is solved."""

from __future__ import annotations

import time

import numpy as np
import pytest
from finite_differences import central_gradient, central_jacobian
from problem_helpers import ipopt, second_differences
from scipy.spatial.transform import Rotation

from nlpik.errors import GoalError, NlpikError, ProblemError
from nlpik.goals import (
    AimGoal,
    BoxRegionGoal,
    HalfSpaceGoal,
    LineGoal,
    OrientationGoal,
    PlaneGoal,
    PoseGoal,
    PositionGoal,
    PostureGoal,
)
from nlpik.kinematics import kinematics
from nlpik.problem import LinearConstraints, build_problem


def _site(fig, q, site):
    P, R = kinematics(fig).sites(q)
    i = fig.site_index[site]
    return R[i], P[i]


def every_kind(fig, seed: int = 0) -> list:
    """One goal of every kind on the figure's sites (chain: tip and mid)."""
    rng = np.random.default_rng(seed)
    Rg = Rotation.random(random_state=seed).as_matrix()
    x, y = tuple(Rg[:, 0]), tuple(Rg[:, 1])
    return [
        PositionGoal("tip", tuple(rng.normal(size=3) * 0.5), 2.0),
        OrientationGoal("mid", x, y, 0.5, (0.4, 0.8)),
        PoseGoal("tip", tuple(rng.normal(size=3) * 0.5), x, y, 1.5),
        AimGoal("mid", (1.5, 0.5, 0.5), 0.7, (0.0, 1.0, 0.0)),
        LineGoal("tip", (0.2, 0.1, 0.0), (1.0, 1.0, 0.0), 0.3),
        PlaneGoal("mid", (0.0, 0.0, 0.1), (0.0, 1.0, 1.0)),
        HalfSpaceGoal("tip", (0.0, 0.0, -0.1), (0.0, 0.0, -1.0), 3.0),
        BoxRegionGoal("tip", (-0.2, -0.2, -0.2), (0.2, 0.2, 0.2), 1.2),
        PostureGoal(
            tuple(rng.normal(size=fig.dof) * 0.2), tuple(rng.uniform(0.5, 2, fig.dof)), 0.1
        ),
    ]


# ---- structure -------------------------------------------------------------------------------
def test_problem_is_inspectable(chain5):
    soft = [PositionGoal("tip", (0.5, 0.2, 0.1), 2.0), PostureGoal(tuple(np.zeros(5)), 1.0, 0.01)]
    hard = [
        PlaneGoal("mid", (0, 0, 0.05), (0, 0, 1)),
        BoxRegionGoal("tip", (-1, -1, -1), (1, 1, 1)),
    ]
    t0 = time.perf_counter()
    problem = build_problem(chain5, soft, hard, hard_tolerance=1e-4)
    wall = time.perf_counter() - t0
    assert problem.dof == 5 and problem.x.shape == (5, 1)
    assert problem.goals == tuple(soft) and problem.hard_goals == tuple(hard)
    # parameters: per goal its weight, then its packed values
    assert problem.p.shape == (sum(1 + g.n_values for g in soft + hard), 1) == (4 + 11 + 7 + 7, 1)
    for b, g in zip(problem.blocks, soft + hard, strict=True):
        assert b.goal is g
        assert problem.p0[b.p_slice.start] == g.weight
        np.testing.assert_array_equal(problem.p0[b.p_slice][1:], g.values())
    # constraint rows: the plane's one band, the box's distance within the tolerance (one norm row)
    assert problem.n_g == 2 and problem.has_constraints
    assert [b.g_slice for b in problem.blocks] == [None, None, slice(0, 1), slice(1, 2)]
    np.testing.assert_array_equal(problem.lbg, [-1e-4, -np.inf])
    np.testing.assert_array_equal(problem.ubg, [1e-4, 0.0])
    np.testing.assert_array_equal(problem.lbx, chain5.lower)
    np.testing.assert_array_equal(problem.ubx, chain5.upper)
    assert 0 < problem.build_time <= wall
    text = problem.describe()
    for part in (
        "chain-5",
        "5 variables",
        "position:tip",
        "posture",
        "hard plane:mid",
        "hard box:tip",
        "2 constraint rows",
        "29 parameters",
    ):
        assert part in text


def test_limits_off_leaves_the_variables_unbounded(chain5):
    problem = build_problem(chain5, [PositionGoal("tip", (0.5, 0, 0))], limits=False)
    assert np.all(problem.lbx == -np.inf) and np.all(problem.ubx == np.inf)
    assert problem.n_g == 0 and not problem.has_constraints


def test_soft_or_hard_is_chosen_at_build_for_the_same_goal(chain5):
    goal = PositionGoal("tip", (0.3, 0.4, 0.2), 2.0)
    q = chain5.random_q(1)
    _, p = _site(chain5, q, "tip")
    soft = build_problem(chain5, goals=[goal])
    hard = build_problem(chain5, constraints=[goal])
    assert soft.n_g == 0 and float(soft.f_fn(q, soft.p0)) == pytest.approx(
        2.0 * np.sum((p - goal.target) ** 2)
    )
    assert float(hard.f_fn(q, hard.p0)) == 0.0 and hard.n_g == 3
    np.testing.assert_allclose(
        np.asarray(hard.g_fn(q, hard.p0)).ravel(), np.array(goal.target) - p, atol=1e-14
    )
    np.testing.assert_array_equal(hard.lbg, 0.0)
    np.testing.assert_array_equal(hard.ubg, 0.0)


def test_one_sided_hard_goals_become_inequalities(chain5):
    q = chain5.random_q(2)
    _, p = _site(chain5, q, "tip")
    n = np.array([0.0, 0.6, 0.8])
    a = np.array([0.1, 0.0, -0.2])
    lo, hi = p - [0.1, 0.2, 0.3], p + [0.3, 0.2, 0.1]
    goals = [HalfSpaceGoal("tip", tuple(a), tuple(n)), BoxRegionGoal("tip", tuple(lo), tuple(hi))]
    problem = build_problem(chain5, constraints=goals)  # hard_tolerance 0: the box's six rows
    g = np.asarray(problem.g_fn(q, problem.p0)).ravel()
    np.testing.assert_allclose(g, np.concatenate([[n @ (p - a)], p - lo, hi - p]), atol=1e-14)
    np.testing.assert_array_equal(problem.lbg, [-np.inf] + [0.0] * 6)
    np.testing.assert_array_equal(problem.ubg, [0.0] + [np.inf] * 6)
    # with a tolerance the box is its distance within it: one row (d² − tol²)/(2 tol) <= 0, d the
    # distance of the site from the box (here inside: d = 0; moved out by (0.05, -0.02, 0) below)
    tol = 1e-3
    problem = build_problem(chain5, constraints=goals, hard_tolerance=tol)
    np.testing.assert_array_equal(problem.lbg, [-np.inf, -np.inf])
    np.testing.assert_array_equal(problem.ubg, [tol, 0.0])
    g = np.asarray(problem.g_fn(q, problem.p0)).ravel()
    np.testing.assert_allclose(g, [n @ (p - a), -tol / 2], atol=1e-14)
    # a box 0.05 short of the site in x and 0.02 beyond it in y: distance² = 0.05² + 0.02²
    shifted = BoxRegionGoal("tip", tuple(lo + [-0.35, 0.22, 0.0]), tuple(hi - [0.35, 0.0, 0.0]))
    moved = build_problem(chain5, constraints=[goals[0], shifted], hard_tolerance=tol)
    g = np.asarray(moved.g_fn(q, moved.p0)).ravel()
    np.testing.assert_allclose(g[1], (0.05**2 + 0.02**2 - tol**2) / (2 * tol), rtol=1e-9)


# ---- Functions against finite differences ----------------------------------------------------
def test_grad_and_hessian_of_all_kinds_together_match_finite_differences(chain5):
    problem = build_problem(chain5, every_kind(chain5))
    q = chain5.random_q(3)

    def f(x):
        return float(problem.f_fn(x, problem.p0))

    fv, grad = problem.grad_fn(q, problem.p0)
    assert float(fv) == pytest.approx(f(q), rel=1e-14)
    np.testing.assert_allclose(
        np.asarray(grad).ravel(), central_gradient(f, q), rtol=1e-6, atol=1e-8
    )
    H = np.asarray(problem.hess_fn(q, problem.p0, 1.0, np.zeros(0)))
    np.testing.assert_allclose(H, second_differences(f, q), rtol=1e-4, atol=1e-5)


def test_hessian_of_the_lagrangian_and_constraint_jacobian_match_finite_differences(chain5):
    soft = [PositionGoal("tip", (0.4, 0.3, 0.2)), PostureGoal(tuple(np.zeros(5)), 1.0, 0.1)]
    hard = [
        OrientationGoal("tip", (0, 0, 1), (1, 0, 0)),
        AimGoal("mid", (1, 1, 1)),
        PlaneGoal("tip", (0, 0, 0.1), (0.3, 0.4, 0.5)),
        LineGoal("mid", (0, 0, 0), (1, 2, 3)),
    ]
    lin = LinearConstraints.from_rows(
        chain5, [{"coeffs": {"j0": 1.0, "j3": -2.0}, "lb": -1.0, "ub": 1.0}]
    )
    problem = build_problem(chain5, soft, hard, linear=lin)
    assert problem.n_g == 6 + 3 + 1 + 2 + 1  # orientation, aim, plane, line, linear row
    q = chain5.random_q(4)
    lam = np.random.default_rng(4).normal(size=problem.n_g)

    def g(x):
        return np.asarray(problem.g_fn(x, problem.p0)).ravel()

    gv, J = problem.jac_g_fn(q, problem.p0)
    np.testing.assert_allclose(np.asarray(gv).ravel(), g(q), atol=1e-15)
    np.testing.assert_allclose(np.asarray(J), central_jacobian(g, q), rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(np.asarray(J)[-1], [1, 0, 0, -2, 0], atol=0)  # the linear row is A
    sigma = 0.7

    def L(x):
        return sigma * float(problem.f_fn(x, problem.p0)) + lam @ g(x)

    H = np.asarray(problem.hess_fn(q, problem.p0, sigma, lam))
    np.testing.assert_allclose(H, second_differences(L, q), rtol=1e-4, atol=1e-5)
    # with σ = 0 only the constraints' curvature is left; the linear row adds none
    lam_lin = np.zeros(problem.n_g)
    lam_lin[-1] = 5.0
    np.testing.assert_allclose(
        np.asarray(problem.hess_fn(q, problem.p0, 0.0, lam_lin)), 0.0, atol=1e-15
    )


def test_residual_function_gives_f_as_a_sum_of_squares(human):
    q = human.random_q(5)
    goals = [
        PoseGoal("left_hand", (0.3, 0.3, 1.2), (1, 0, 0), (0, 1, 0), 2.0),
        AimGoal("eyes", (2, 0, 1.5), 0.5),
        PlaneGoal("right_foot", (0, 0, 0), (0, 0, 1), 3.0),
        PostureGoal(tuple(human.rest), 1.0, 0.01),
    ]
    problem = build_problem(human, goals)
    r, J = problem.residual_fn(q, problem.p0)
    r = np.asarray(r).ravel()
    assert r.size == 9 + 3 + 1 + human.dof
    assert r @ r == pytest.approx(float(problem.f_fn(q, problem.p0)), rel=1e-12)

    def res(x):
        return np.asarray(problem.residual_fn(x, problem.p0)[0]).ravel()

    np.testing.assert_allclose(np.asarray(J), central_jacobian(res, q), rtol=1e-6, atol=1e-8)


def test_fast_functions_agree_with_the_plain_ones(chain5):
    problem = build_problem(
        chain5, [PositionGoal("tip", (0.5, 0.1, 0.2))], [PlaneGoal("mid", (0, 0, 0), (0, 0, 1))]
    )
    q = chain5.random_q(6)
    f, grad = problem.fast("grad_fn")(q, problem.p0)
    assert np.asarray(f).item() == pytest.approx(float(problem.f_fn(q, problem.p0)), rel=1e-15)
    np.testing.assert_allclose(
        grad.ravel(), np.asarray(problem.grad_fn(q, problem.p0)[1]).ravel(), rtol=1e-15
    )
    (_g, J) = problem.fast("jac_g_fn")(q, problem.p0)
    np.testing.assert_allclose(J, np.asarray(problem.jac_g_fn(q, problem.p0)[1]), rtol=1e-15)
    assert problem.fast("grad_fn") is problem.fast("grad_fn")
    with pytest.raises(
        ProblemError, match=r"unknown function 'gradient'; valid: 'f_fn', 'grad_fn'"
    ):
        problem.fast("gradient")


# ---- hard and soft reach the same pose -------------------------------------------------------
def test_hard_goal_and_heavily_weighted_soft_goal_reach_the_same_pose(chain7):
    q_star = chain7.random_q(7) * 0.7
    _, target = _site(chain7, q_star, "tip")
    # makes the optimum unique
    posture = PostureGoal(tuple(np.zeros(7)), tuple(np.linspace(1.0, 2.0, 7)))
    x0 = np.full(7, 0.1)
    q_hard, _ = ipopt(build_problem(chain7, [posture], [PositionGoal("tip", tuple(target))]), x0)
    q_soft, _ = ipopt(build_problem(chain7, [posture, PositionGoal("tip", tuple(target), 1e7)]), x0)
    _, p_hard = _site(chain7, q_hard, "tip")
    assert np.linalg.norm(p_hard - target) < 1e-8  # the hard goal holds
    # and the posture term chose a different θ than q*
    assert np.linalg.norm(q_hard - q_star) > 0.05
    np.testing.assert_allclose(q_soft, q_hard, atol=1e-5)
    # the soft solution's residual shrinks like 1/w
    q_soft3, _ = ipopt(
        build_problem(chain7, [posture, PositionGoal("tip", tuple(target), 1e3)]), x0
    )
    e3 = np.linalg.norm(_site(chain7, q_soft3, "tip")[1] - target)
    e7 = np.linalg.norm(_site(chain7, q_soft, "tip")[1] - target)
    assert e7 < 1e-3 * e3


def test_hard_one_sided_goal_is_met_by_the_solver(human):
    q0 = human.rest.copy()
    # stay above z = 1.2
    problem = build_problem(
        human,
        [PositionGoal("left_hand", (0.4, 0.4, 1.0))],
        [HalfSpaceGoal("left_hand", (0, 0, 1.2), (0, 0, -1.0))],
    )
    q, _ = ipopt(problem, q0)
    _, p = _site(human, q, "left_hand")
    assert p[2] >= 1.2 - 1e-8
    assert p[2] == pytest.approx(1.2, abs=1e-6)  # the soft goal pulls it down onto the boundary


# ---- parameters: one build, many targets ----------------------------------------------------
def test_pack_with_new_targets_changes_only_their_entries(chain5):
    goals = every_kind(chain5, seed=1)
    problem = build_problem(chain5, goals)
    moved = list(goals)
    moved[0] = PositionGoal("tip", (0.9, -0.1, 0.3), goals[0].weight)
    moved[4] = LineGoal("tip", (0.0, 0.0, 0.5), (0.0, 1.0, 0.0), goals[4].weight)
    p = problem.pack(moved)
    changed = np.flatnonzero(p != problem.p0)
    b0, b4 = problem.blocks[0].p_slice, problem.blocks[4].p_slice
    expected = set(range(b0.start + 1, b0.stop)) | set(range(b4.start + 1, b4.stop))
    assert set(changed) <= expected and len(changed) >= 4
    np.testing.assert_array_equal(p[b0.start + 1 : b0.stop], (0.9, -0.1, 0.3))
    # f at the new p is the closed form of the new goals
    q = chain5.random_q(8)
    _R, pos = _site(chain5, q, "tip")
    single = build_problem(chain5, [goals[0]])
    f_new = float(single.f_fn(q, single.pack([moved[0]])))
    assert f_new == pytest.approx(
        goals[0].weight * np.sum((np.array([0.9, -0.1, 0.3]) - pos) ** 2), rel=1e-12
    )
    assert problem.pack() is not problem.p0 and np.array_equal(problem.pack(), problem.p0)


def test_pack_carries_weights(chain5):
    problem = build_problem(chain5, [PositionGoal("tip", (0.5, 0, 0), 1.0)])
    q = chain5.random_q(9)
    f1 = float(problem.f_fn(q, problem.p0))
    f4 = float(problem.f_fn(q, problem.pack([PositionGoal("tip", (0.5, 0, 0), 4.0)])))
    assert f4 == pytest.approx(4.0 * f1, rel=1e-14)


def test_pack_refuses_a_different_structure(chain5):
    goals = [
        PositionGoal("tip", (0.5, 0, 0)),
        AimGoal("mid", (1, 0, 0), axis=(0, 0, 1)),
        PostureGoal(tuple(np.zeros(5))),
    ]
    problem = build_problem(chain5, goals, [PlaneGoal("mid", (0, 0, 0), (0, 0, 1))])
    cases = [
        (
            [PositionGoal("mid", (0.5, 0, 0))] + goals[1:],
            r"soft goal 0: position:mid does not match the built position:tip",
        ),
        (
            [PlaneGoal("tip", (0, 0, 0), (0, 0, 1))] + goals[1:],
            r"soft goal 0: plane:tip does not match",
        ),
        (
            [goals[0], AimGoal("mid", (1, 0, 0), axis=(0, 1, 0)), goals[2]],
            r"soft goal 1: aim:mid does not match",
        ),
        (goals[:2], r"soft goals: the problem was built with 3, got 2"),
        (goals[:2] + [PostureGoal(tuple(np.zeros(4)))], r"soft goal 2: posture does not match"),
    ]
    for new, message in cases:
        with pytest.raises(GoalError, match=message):
            problem.pack(new)
    with pytest.raises(GoalError, match=r"hard goals: the problem was built with 1, got 0"):
        problem.pack(goals, hard=[])


def test_goals_at_of_pack_returns_the_given_goals(chain5):
    goals = every_kind(chain5, seed=2)
    problem = build_problem(chain5, goals[:5], goals[5:])
    new_soft = every_kind(chain5, seed=3)[:5]
    new_hard = [dataclass_with_weight(g, 2.5) for g in every_kind(chain5, seed=4)[5:]]
    back = problem.goals_at(problem.pack(new_soft, new_hard))
    assert [g for g, _ in back] == new_soft + new_hard
    assert [h for _, h in back] == [False] * 5 + [True] * 4
    assert [g for g, _ in problem.goals_at()] == goals  # p0: the goals it was built with


def dataclass_with_weight(goal, w):
    import dataclasses

    return dataclasses.replace(goal, weight=w)


# ---- judging a joint vector ------------------------------------------------------------------
def test_errors_violations_and_success_at_a_known_pose(chain5):
    q_star = chain5.random_q(10) * 0.8
    R, p = _site(chain5, q_star, "tip")
    lin = LinearConstraints.from_rows(
        chain5, [{"coeffs": {"j0": 1, "j1": 1}, "ub": float(q_star[0] + q_star[1])}]
    )
    problem = build_problem(
        chain5,
        [PoseGoal("tip", tuple(p), tuple(R[:, 0]), tuple(R[:, 1]))],
        [PlaneGoal("tip", tuple(p), (0, 0, 1))],
        linear=lin,
    )
    (errs_soft, errs_hard) = problem.goal_errors(q_star)
    assert (
        errs_soft["position"] < 1e-12
        and errs_soft["orientation"] < 1e-7
        and errs_hard["distance"] < 1e-12
    )
    v = problem.violations(q_star)
    assert v["bounds"] == 0 and v["linear"] < 1e-12 and v["hard"] < 1e-12
    assert problem.success(q_star)
    # turn j4 (the last joint, about z, 0.2 m from the tip) by 0.1 rad: the tip frame turns by 0.1
    # and the tip moves along a chord of 2 · 0.2 · sin(0.05); then break the limits and the row
    q = q_star.copy()
    q[4] += 0.1
    errs = problem.goal_errors(q)[0]
    assert errs["orientation"] == pytest.approx(0.1, rel=1e-9)
    assert errs["position"] == pytest.approx(2 * 0.2 * np.sin(0.05), rel=1e-9)
    assert not problem.success(q)
    tip_z = abs((_site(chain5, q, "tip")[1] - p)[2])
    # the hard plane row
    assert problem.violations(q)["hard"] == pytest.approx(tip_z, rel=1e-9, abs=1e-15)
    pose_only = build_problem(chain5, problem.goals)
    assert not pose_only.success(q, tolerances={"orientation": 0.11})
    assert pose_only.success(q, tolerances={"orientation": 0.11, "position": 0.03})
    q = q_star.copy()
    q[0] = chain5.upper[0] + 0.3
    v = problem.violations(q)
    assert v["bounds"] == pytest.approx(0.3) and v["linear"] == pytest.approx(q[0] - q_star[0])
    # j0 turns about world z: the plane z = const still holds
    assert v["hard"] < 1e-12 and not problem.success(q)
    assert problem.violations(q)["linear"] == pytest.approx(lin.violation(q))


def test_nlp_dict_is_what_nlpsol_takes(chain5):
    problem = build_problem(chain5, [PositionGoal("tip", (0.3, 0.3, 0.3))])
    nlp = problem.nlp()
    assert set(nlp) == {"x", "p", "f", "g"} and nlp["x"] is problem.x and nlp["p"] is problem.p
    q, f = ipopt(problem, np.full(5, 0.2))
    assert f < 1e-16 and np.linalg.norm(_site(chain5, q, "tip")[1] - [0.3, 0.3, 0.3]) < 1e-8


def test_one_build_serves_many_targets(chain5):
    problem = build_problem(chain5, [PositionGoal("tip", (0.5, 0.0, 0.0))])
    rng = np.random.default_rng(11)
    for _ in range(3):
        _, t = _site(chain5, chain5.random_q(rng) * 0.8, "tip")
        q, _f = ipopt(problem, np.full(5, 0.1), problem.pack([PositionGoal("tip", tuple(t))]))
        assert np.linalg.norm(_site(chain5, q, "tip")[1] - t) < 1e-7


# ---- bad input: a clear nlpik error at build time --------------------------------------------
def test_unknown_site_lists_the_valid_sites(chain5, human):
    with pytest.raises(
        GoalError,
        match=r"position:hand: figure 'chain-5' has no site 'hand'; "
        r"valid sites: 'base', 'mid', 'tip'",
    ):
        build_problem(chain5, [PositionGoal("hand", (0, 0, 0))])
    with pytest.raises(
        GoalError,
        match=r"aim:eye: figure 'humanoid' has no site 'eye' \(did you mean 'eyes'\?\); "
        r"valid sites: .*'eyes'",
    ):
        build_problem(human, constraints=[AimGoal("eye", (1, 0, 1))])


def test_empty_goal_set_is_an_error(chain5):
    with pytest.raises(ProblemError, match="needs at least one goal"):
        build_problem(chain5, [], [])
    with pytest.raises(ProblemError, match="needs at least one goal"):
        build_problem(chain5, linear=LinearConstraints.equal_coordinates(chain5, [["j0", "j1"]]))


def test_posture_reference_of_the_wrong_length_is_an_error(chain5):
    with pytest.raises(
        GoalError, match=r"posture goal: reference has 4 entries but 'chain-5' has 5 DoF"
    ):
        build_problem(chain5, [PostureGoal(tuple(np.zeros(4)))])


def test_linear_constraints_of_the_wrong_width_are_an_error(chain5):
    lin = LinearConstraints(np.ones((2, 4)), -1.0, 1.0)
    with pytest.raises(ProblemError, match=r"A has 4 columns but the figure has 5 DoF"):
        build_problem(chain5, [PositionGoal("tip", (0.5, 0, 0))], linear=lin)


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"hard_tolerance": -1e-3}, r"hard_tolerance must be finite and >= 0; got -0\.001"),
        ({"hard_tolerance": np.nan}, r"hard_tolerance must be finite"),
        (
            {"tolerances": {"angle": 0.1}},
            r"unknown tolerance 'angle'; valid: 'position', 'orientation'",
        ),
        ({"tolerances": {"position": 0.0}}, r"tolerance 'position' must be a number > 0"),
    ],
)
def test_bad_options_are_problem_errors(chain5, kwargs, message):
    with pytest.raises(ProblemError, match=message):
        build_problem(chain5, [PositionGoal("tip", (0.5, 0, 0))], **kwargs)


def test_things_that_are_not_goals_are_refused(chain5):
    with pytest.raises(ProblemError, match="goals must be Goal objects; got str"):
        build_problem(chain5, ["position:tip:1,0,0"])
    with pytest.raises(NlpikError):
        build_problem(chain5, constraints=[{"kind": "position"}])


def test_tolerances_override_the_defaults(chain5):
    problem = build_problem(
        chain5, [PositionGoal("tip", (0.5, 0, 0))], tolerances={"position": 0.05}
    )
    assert problem.tolerances["position"] == 0.05 and problem.tolerances["orientation"] == 1e-2


def test_hard_tolerance_widens_the_rows_once(chain5):
    q = chain5.random_q(12)
    _, p = _site(chain5, q, "tip")
    tol = {"distance": 1.0}  # judge the rows alone
    for offset, ok in ((0.5e-3, True), (1.5e-3, False)):
        # the tip is `offset` above it
        plane = PlaneGoal("tip", tuple(p - [0, 0, offset]), (0, 0, 1))
        problem = build_problem(chain5, constraints=[plane], hard_tolerance=1e-3, tolerances=tol)
        assert problem.violations(q)["hard"] == pytest.approx(max(0.0, offset - 1e-3), abs=1e-12)
        assert problem.success(q) is ok


@pytest.mark.parametrize(
    "u", [(1.0, 2.0, 2.0), (0.3, -0.2, -0.9), (0.0, 0.0, -1.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)]
)
def test_hard_line_goal_is_two_rows_measuring_the_distance(chain5, u):
    q = chain5.random_q(13)
    _, p = _site(chain5, q, "tip")
    a = np.array([0.1, -0.3, 0.2])
    problem = build_problem(chain5, constraints=[LineGoal("tip", tuple(a), u)])
    assert problem.n_g == 2  # a line leaves two directions to fix, not three
    g = np.asarray(problem.g_fn(q, problem.p0)).ravel()
    un = np.array(u) / np.linalg.norm(u)
    assert g @ g == pytest.approx(np.sum(np.cross(p - a, un) ** 2), rel=1e-12)
    J = np.asarray(problem.jac_g_fn(q, problem.p0)[1])

    def gf(x):
        return np.asarray(problem.g_fn(x, problem.p0)).ravel()

    np.testing.assert_allclose(J, central_jacobian(gf, q), rtol=1e-6, atol=1e-9)
    assert np.linalg.matrix_rank(J, tol=1e-8) == 2
    # the solver puts the tip on the line
    x, _ = ipopt(
        build_problem(
            chain5,
            [PostureGoal(tuple(np.zeros(5)), 1.0, 1e-2)],
            [LineGoal("tip", (0.3, 0.0, 0.0), u)],
        ),
        np.full(5, 0.1),
    )
    _, px = _site(chain5, x, "tip")
    assert np.linalg.norm(np.cross(px - [0.3, 0.0, 0.0], un)) < 1e-8
