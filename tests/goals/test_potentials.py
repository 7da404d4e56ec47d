"""Every goal kind's potential, gradient and Hessian, checked against closed forms, central finite
differences and scipy — through the built problem's f_fn / grad_fn / hess_fn."""

from __future__ import annotations

import zlib
from functools import cache

import numpy as np
import pytest
from finite_differences import central_gradient, central_jacobian
from goal_helpers import potential
from scipy.spatial.transform import Rotation

from nlpik.figure import chain, humanoid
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
from nlpik.problem import build_problem

KINDS = ("position", "orientation", "pose", "aim", "line", "plane", "halfspace", "box", "posture")
# (figure, site): a serial chain's tip and middle, and three sites of different limbs of a tree.
CASES = (
    ("chain-5", "tip"),
    ("chain-5", "mid"),
    ("humanoid", "left_hand"),
    ("humanoid", "eyes"),
    ("humanoid", "right_foot"),
)


@cache
def _figure(name: str):
    return chain(5) if name == "chain-5" else humanoid()


def _unit(rng) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _frame(fig, site: str, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    P, R = kinematics(fig).sites(q)
    i = fig.site_index[site]
    return R[i], P[i]


def random_goal(kind: str, fig, site: str, q: np.ndarray, seed: int, inside: bool = False):
    """A goal of ``kind`` on ``site`` whose target is random and NOT met at q (or, for the one-sided
    goals with ``inside``, met with a margin), away from every kink and singularity."""
    rng = np.random.default_rng(seed)
    _R, p = _frame(fig, site, q)
    w = float(rng.uniform(0.5, 2.0))
    away = p + rng.uniform(0.2, 0.5) * _unit(rng)  # a point at least 0.2 m from the site
    if kind == "position":
        return PositionGoal(site, tuple(away), w)
    if kind in ("orientation", "pose"):
        Rg = Rotation.random(random_state=seed).as_matrix()
        scale = tuple(rng.uniform(0.3, 1.5, 2))
        if kind == "orientation":
            return OrientationGoal(site, tuple(Rg[:, 0]), tuple(Rg[:, 1]), w, scale)
        return PoseGoal(site, tuple(away), tuple(Rg[:, 0]), tuple(Rg[:, 1]), w, scale)
    if kind == "aim":
        return AimGoal(site, tuple(p + rng.uniform(0.5, 1.0) * _unit(rng)), w, tuple(_unit(rng)))
    if kind == "line":  # through a point 0.2–0.5 m away, along a direction not unit length
        u = np.cross(away - p, _unit(rng))
        return LineGoal(site, tuple(away), tuple(2.0 * u / np.linalg.norm(u)), w)
    if kind == "plane":  # through that point, facing the site
        return PlaneGoal(site, tuple(away), tuple(3.0 * (away - p)), w)
    if kind == "halfspace":
        n = _unit(rng)
        return HalfSpaceGoal(site, tuple(p + (0.2 if inside else -0.2) * n), tuple(n), w)
    if kind == "box":
        if inside:
            return BoxRegionGoal(site, tuple(p - 0.2), tuple(p + 0.2), w)
        # outside by 0.05 below x, 0.05 above y, inside along z
        return BoxRegionGoal(site, tuple(p + [0.05, -0.3, -0.3]), tuple(p + [0.3, -0.05, 0.3]), w)
    if kind == "posture":
        ref = fig.rest + 0.3 * rng.normal(size=fig.dof)
        return PostureGoal(tuple(ref), tuple(rng.uniform(0.1, 3.0, fig.dof)), w)
    raise AssertionError(kind)


@cache
def _case(kind: str, fig_name: str, site: str, inside: bool = False):
    """(problem, q, goal) at a random non-degenerate point, built once per case."""
    fig = _figure(fig_name)
    seed = zlib.crc32(f"{kind}/{fig_name}/{site}/{inside}".encode())
    q = fig.random_q(seed)
    goal = random_goal(kind, fig, site, q, seed, inside)
    return build_problem(fig, [goal]), q, goal


def _f(problem, q, p=None) -> float:
    return float(problem.f_fn(q, problem.p0 if p is None else p))


def _grad(problem, q) -> np.ndarray:
    return np.asarray(problem.grad_fn(q, problem.p0)[1]).ravel()


# ---- values against the closed forms of the issue ----------------------------------------------
@pytest.mark.parametrize("fig_name,site", CASES)
@pytest.mark.parametrize("kind", KINDS)
def test_potential_equals_weight_times_closed_form(kind, fig_name, site):
    problem, q, goal = _case(kind, fig_name, site)
    R, p = _frame(problem.figure, site, q)
    expected = goal.weight * potential(goal, R, p, q)
    assert expected > 1e-3  # the random goal is not met: a real comparison
    assert _f(problem, q) == pytest.approx(expected, rel=1e-10, abs=1e-14)


# ---- derivatives against central differences ---------------------------------------------------
@pytest.mark.parametrize("fig_name,site", CASES)
@pytest.mark.parametrize("kind", KINDS)
def test_gradient_matches_central_differences(kind, fig_name, site):
    problem, q, _ = _case(kind, fig_name, site)
    fd = central_gradient(lambda x: _f(problem, x), q)
    grad = _grad(problem, q)
    assert np.linalg.norm(fd) > 1e-3
    np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("fig_name,site", CASES)
@pytest.mark.parametrize("kind", KINDS)
def test_hessian_matches_central_differences_of_gradient(kind, fig_name, site):
    problem, q, _ = _case(kind, fig_name, site)
    H = np.asarray(problem.hess_fn(q, problem.p0, 1.0, np.zeros(0)))
    fd = central_jacobian(lambda x: _grad(problem, x), q, h=1e-5)
    assert np.linalg.norm(fd) > 1e-3
    np.testing.assert_allclose(H, fd, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(H, H.T, atol=1e-12)


@pytest.mark.parametrize("fig_name,site", CASES)
def test_hessian_scales_with_sigma(fig_name, site):
    problem, q, _ = _case("pose", fig_name, site)
    H1 = np.asarray(problem.hess_fn(q, problem.p0, 1.0, np.zeros(0)))
    H3 = np.asarray(problem.hess_fn(q, problem.p0, 3.0, np.zeros(0)))
    np.testing.assert_allclose(H3, 3.0 * H1, rtol=1e-12, atol=1e-14)


# ---- one-sided goals: zero inside, C¹ potential outside ----------------------------------------
@pytest.mark.parametrize("fig_name,site", CASES)
@pytest.mark.parametrize("kind", ["halfspace", "box"])
def test_one_sided_goal_inside_has_zero_value_gradient_and_hessian(kind, fig_name, site):
    problem, q, _ = _case(kind, fig_name, site, inside=True)
    assert _f(problem, q) == 0.0
    np.testing.assert_array_equal(_grad(problem, q), 0.0)
    np.testing.assert_array_equal(np.asarray(problem.hess_fn(q, problem.p0, 1.0, np.zeros(0))), 0.0)
    # finite differences agree: the site stays inside for small moves
    np.testing.assert_allclose(central_gradient(lambda x: _f(problem, x), q, h=1e-4), 0.0, atol=0)


@pytest.mark.parametrize("kind", ["halfspace", "box"])
def test_one_sided_goal_outside_grows_with_squared_distance(kind):
    fig = _figure("chain-5")
    q = fig.random_q(11)
    _R, p = _frame(fig, "tip", q)
    n = np.array([0.0, 0.0, 1.0])
    for s in (0.01, 0.1, 0.4):  # the site is s above the plane / the box's top face
        goal = (
            HalfSpaceGoal("tip", tuple(p - s * n), tuple(n))
            if kind == "halfspace"
            else BoxRegionGoal("tip", tuple(p - 1.0), tuple(p + [1.0, 1.0, -s]))
        )
        assert _f(build_problem(fig, [goal]), q) == pytest.approx(s**2, rel=1e-9)


# ---- zero exactly at a satisfied goal, positive once the frame leaves it ------------------------
def satisfied_goal(kind: str, fig, site: str, q: np.ndarray, rng):
    """A goal that q meets exactly, written from the numeric FK frame of ``site`` at q."""
    R, p = _frame(fig, site, q)
    if kind == "position":
        return PositionGoal(site, tuple(p))
    if kind == "orientation":
        return OrientationGoal(site, tuple(R[:, 0]), tuple(R[:, 1]), scale=(0.7, 1.3))
    if kind == "pose":
        return PoseGoal(site, tuple(p), tuple(R[:, 0]), tuple(R[:, 1]))
    if kind == "aim":
        axis = _unit(rng)
        return AimGoal(site, tuple(p + 0.8 * R @ axis), axis=tuple(axis))
    if kind == "line":
        u = _unit(rng)
        return LineGoal(site, tuple(p + 0.4 * u), tuple(u))
    if kind == "plane":
        n = _unit(rng)
        return PlaneGoal(site, tuple(p + 0.4 * np.cross(n, _unit(rng))), tuple(n))
    if kind == "halfspace":  # p on the boundary plane
        return HalfSpaceGoal(site, tuple(p), tuple(_unit(rng)))
    if kind == "box":  # p on the box's upper x face
        return BoxRegionGoal(site, tuple(p - 0.1), tuple(p + [0.0, 0.1, 0.1]))
    if kind == "posture":
        return PostureGoal(tuple(q), 2.0)
    raise AssertionError(kind)


def _leaving_direction(goal, fig, site: str, q: np.ndarray, rng) -> np.ndarray:
    """A joint step that moves the frame out of the goal's set (first order)."""
    if goal.kind == "posture":
        return rng.normal(size=fig.dof)
    Jp = kinematics(fig).jacobian(q, site)[:3]
    if goal.kind == "line":
        u = np.array(goal.direction)
        m = np.cross(u, _unit(rng))  # a direction off the line
        return Jp.T @ m
    if goal.kind in ("plane", "halfspace"):
        # along the normal: off the plane, out of the half-space
        return Jp.T @ np.array(goal.normal)
    if goal.kind == "box":
        return Jp.T @ np.array([1.0, 0.0, 0.0])  # out through the upper x face
    return rng.normal(size=fig.dof)


@pytest.mark.parametrize("fig_name,site", CASES)
@pytest.mark.parametrize("kind", KINDS)
def test_potential_is_zero_at_satisfied_goal_and_positive_elsewhere(kind, fig_name, site):
    fig = _figure(fig_name)
    rng = np.random.default_rng(zlib.crc32(f"{kind}/{site}".encode()))
    q = fig.random_q(rng) * 0.8  # inside the limits with room to move
    goal = satisfied_goal(kind, fig, site, q, rng)
    problem = build_problem(fig, [goal], limits=False)
    assert _f(problem, q) == pytest.approx(0.0, abs=1e-24)
    assert all(v == pytest.approx(0.0, abs=1e-9) for v in problem.goal_errors(q)[0].values())
    d = _leaving_direction(goal, fig, site, q, rng)
    q2 = q + 1e-2 * d / np.linalg.norm(d)
    R2, p2 = _frame(fig, site, q2)
    f2 = _f(problem, q2)
    assert f2 > 1e-9
    assert f2 == pytest.approx(potential(goal, R2, p2, q2), rel=1e-9)


# ---- orientation: the identity of the issue and the scale factors ------------------------------
@pytest.mark.parametrize("fig_name,site", CASES)
def test_orientation_potential_identity_for_unit_axes(fig_name, site):
    fig = _figure(fig_name)
    rng = np.random.default_rng(5)
    Rg = Rotation.random(random_state=7).as_matrix()
    x_g, y_g = Rg[:, 0], Rg[:, 1]
    problem = build_problem(fig, [OrientationGoal(site, tuple(x_g), tuple(y_g), 1.0, (1.0, 1.0))])
    for _ in range(5):
        q = fig.random_q(rng)
        R, _ = _frame(fig, site, q)
        rhs = 4.0 - 2.0 * (x_g @ R[:, 0] + y_g @ R[:, 1])
        assert _f(problem, q) == pytest.approx(rhs, rel=1e-10, abs=1e-12)


def test_orientation_scale_factors_weight_the_two_axes_separately():
    fig = _figure("chain-5")
    q = fig.random_q(3)
    Rg = Rotation.random(random_state=3).as_matrix()
    R, _ = _frame(fig, "tip", q)
    ex = np.sum((Rg[:, 0] - R[:, 0]) ** 2)
    ey = np.sum((Rg[:, 1] - R[:, 1]) ** 2)
    for cx, cy in ((1.0, 0.0), (0.0, 1.0), (0.5, 2.0)):
        goal = OrientationGoal("tip", tuple(Rg[:, 0]), tuple(Rg[:, 1]), scale=(cx, cy))
        assert _f(build_problem(fig, [goal]), q) == pytest.approx(
            cx**2 * ex + cy**2 * ey, rel=1e-10
        )


def test_pose_potential_is_position_plus_orientation():
    fig = _figure("humanoid")
    q = fig.random_q(9)
    Rg = Rotation.random(random_state=9).as_matrix()
    t = (0.2, 0.3, 1.1)
    pose = PoseGoal("left_hand", t, tuple(Rg[:, 0]), tuple(Rg[:, 1]), 1.0, (0.4, 0.6))
    pos = PositionGoal("left_hand", t)
    ori = OrientationGoal("left_hand", tuple(Rg[:, 0]), tuple(Rg[:, 1]), 1.0, (0.4, 0.6))
    f_pose = _f(build_problem(fig, [pose]), q)
    assert f_pose == pytest.approx(
        _f(build_problem(fig, [pos]), q) + _f(build_problem(fig, [ori]), q), rel=1e-12
    )


def test_aim_potential_is_two_minus_two_cos_angle():
    fig = _figure("humanoid")
    rng = np.random.default_rng(2)
    goal = AimGoal("eyes", (2.0, 0.5, 1.4))  # gaze along the site's x axis
    problem = build_problem(fig, [goal])
    for _ in range(5):
        q = fig.random_q(rng)
        R, p = _frame(fig, "eyes", q)
        a, d = R[:, 0], np.array(goal.target) - p
        angle = np.arctan2(np.linalg.norm(np.cross(a, d)), a @ d)
        assert _f(problem, q) == pytest.approx(2.0 - 2.0 * np.cos(angle), rel=1e-10)


def test_posture_weights_each_joint_by_its_stiffness():
    fig = _figure("chain-5")
    ref = np.array([0.1, -0.2, 0.3, 0.0, 0.5])
    k = np.array([0.0, 1.0, 2.0, 3.0, 10.0])
    problem = build_problem(fig, [PostureGoal(tuple(ref), tuple(k), weight=0.5)])
    for j in range(fig.dof):
        q = ref.copy()
        q[j] += 0.1
        assert _f(problem, q) == pytest.approx(0.5 * k[j] * 0.01, abs=1e-15)
    # a scalar stiffness applies to every joint
    scalar = build_problem(fig, [PostureGoal(tuple(ref), 2.0)])
    assert _f(scalar, ref + 0.1) == pytest.approx(2.0 * 5 * 0.01)


# ---- many goals on many sites at once, each its own weight -------------------------------------
def test_goals_on_many_sites_sum_their_weighted_potentials():
    fig = _figure("humanoid")
    q = fig.random_q(21)
    sites = [
        "left_hand",
        "right_hand",
        "eyes",
        "left_foot",
        "right_foot",
        "head_top",
        "chest",
        "left_hand",
        "pelvis",
    ]
    goals = [
        random_goal(kind, fig, site, q, seed=100 + i)
        for i, (kind, site) in enumerate(zip(KINDS, sites, strict=True))
    ]
    problem = build_problem(fig, goals)
    P, R = kinematics(fig).sites(q)
    expected = 0.0
    for g in goals:
        i = fig.site_index.get(getattr(g, "site", None), 0)
        expected += g.weight * potential(g, R[i], P[i], q)
    assert _f(problem, q) == pytest.approx(expected, rel=1e-10)
    fd = central_gradient(lambda x: _f(problem, x), q)
    np.testing.assert_allclose(_grad(problem, q), fd, rtol=1e-6, atol=1e-7)
    # doubling one goal's weight adds exactly its potential once more
    g0 = goals[0]
    p = problem.pack([PositionGoal(g0.site, g0.target, 2 * g0.weight)] + goals[1:])
    i = fig.site_index[g0.site]
    assert _f(problem, q, p) == pytest.approx(
        expected + g0.weight * potential(g0, R[i], P[i], q), rel=1e-10
    )


def test_weight_zero_removes_a_goal():
    fig = _figure("chain-5")
    q = fig.random_q(4)
    a = PositionGoal("tip", (0.3, 0.2, 0.1), 0.0)
    b = PositionGoal("mid", (0.1, 0.1, 0.1), 1.0)
    R, p = _frame(fig, "mid", q)
    assert _f(build_problem(fig, [a, b]), q) == pytest.approx(potential(b, R, p, q), rel=1e-12)
