"""Degenerate cases, as properties: objective, gradient, Hessian and errors stay finite.

Antipodal and near-identical orientations, an aim target at the eye, zero-length and parallel axes,
a fully stretched (singular) chain, targets at the edge of reach — the objective, its gradient and
Hessian stay finite, and so do the errors (which match closed forms where there is one).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from nlpik.errors import FigureError, GoalError
from nlpik.figure import Figure, Joint, Site, chain, revolute
from nlpik.goals import AimGoal, LineGoal, OrientationGoal, PoseGoal, PositionGoal
from nlpik.kinematics import kinematics
from nlpik.problem import build_problem
from nlpik.solvers import solve

SETTINGS = settings(max_examples=20, deadline=None)
_f = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)
directions = (
    st.tuples(_f, _f, _f)
    .filter(lambda v: np.linalg.norm(v) > 0.1)
    .map(lambda v: np.asarray(v) / np.linalg.norm(v))
)
seeds = st.integers(0, 10_000)
#: angles between a site's frame and its target: identical, round-off apart, tiny, near and at π
DEGENERATE_ANGLES = st.sampled_from(
    [0.0, 1e-15, 1e-12, 1e-8, 1e-4, math.pi - 1e-8, math.pi - 1e-12, math.pi]
)


@functools.cache
def _chain() -> Figure:
    return chain(4)


@functools.cache
def _problem(kind: str):
    """One built problem per goal structure; the properties vary its targets through pack()."""
    fig = _chain()
    R, p = np.eye(3), np.zeros(3)
    goal = {
        "pose": PoseGoal("tip", (0.5, 0, 0), tuple(R[:, 0]), tuple(R[:, 1])),
        "orientation": OrientationGoal("tip", tuple(R[:, 0]), tuple(R[:, 1])),
        "aim": AimGoal("tip", (2.0, 0.0, 0.0)),
        "position": PositionGoal("tip", tuple(p)),
        "line": LineGoal("tip", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0)),
    }[kind]
    return build_problem(fig, [goal])


def _assert_finite_everywhere(problem, q, p):
    f, g = (np.asarray(a) for a in problem.grad_fn(q, p))
    H = np.asarray(problem.hess_fn(q, p, 1.0, np.zeros(0)))
    assert np.all(np.isfinite(f)) and np.all(np.isfinite(g)) and np.all(np.isfinite(H)), (f, g, H)
    errors = problem.goal_errors(q, p)
    assert all(math.isfinite(v) for e in errors for v in e.values()), errors
    return errors


def _turned(R: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    return R @ Rotation.from_rotvec(axis * angle).as_matrix()


@SETTINGS
@given(seeds, directions, DEGENERATE_ANGLES)
def test_orientation_targets_identical_or_antipodal_stay_finite_and_measure_the_angle(
    seed, axis, angle
):
    fig = _chain()
    q = fig.random_q(seed)
    T = kinematics(fig).pose(q, "tip")
    Rg = _turned(T[:3, :3], axis, angle)
    for kind, goal in (
        ("orientation", OrientationGoal("tip", tuple(Rg[:, 0]), tuple(Rg[:, 1]))),
        ("pose", PoseGoal("tip", tuple(T[:3, 3]), tuple(Rg[:, 0]), tuple(Rg[:, 1]))),
    ):
        problem = _problem(kind)
        errors = _assert_finite_everywhere(problem, q, problem.pack([goal]))
        # the goal's axes were rounded to unit length: the angle is known to ~1e-15
        assert errors[0]["orientation"] == pytest.approx(angle, abs=1e-12)


@SETTINGS
@given(seeds, directions, st.sampled_from([0.0, 1e-300, 1e-15, 1e-9, 1e-4]))
def test_an_aim_target_at_the_eye_stays_finite(seed, direction, offset):
    fig = _chain()
    q = fig.random_q(seed)
    T = kinematics(fig).pose(q, "tip")
    problem = _problem("aim")
    goal = AimGoal("tip", tuple(T[:3, 3] + offset * direction))
    errors = _assert_finite_everywhere(problem, q, problem.pack([goal]))
    assert 0.0 <= errors[0]["aim"] <= math.pi


@SETTINGS
@given(seeds, st.sampled_from([1.0, -1.0]), st.floats(0.1, 3.0))
def test_aim_along_or_against_the_axis_is_zero_or_pi(seed, sign, distance):
    fig = _chain()
    q = fig.random_q(seed)
    T = kinematics(fig).pose(q, "tip")
    problem = _problem("aim")
    # the site's x axis, or opposite
    goal = AimGoal("tip", tuple(T[:3, 3] + sign * distance * T[:3, 0]))
    errors = _assert_finite_everywhere(problem, q, problem.pack([goal]))
    assert errors[0]["aim"] == pytest.approx(0.0 if sign > 0 else math.pi, abs=1e-7)


@SETTINGS
@given(st.sampled_from([0.0, 1e-12, 1e-6, 1.0 - 1e-12, 1.0, 1.0 + 1e-9, 2.0]), directions)
def test_a_stretched_chain_and_targets_at_the_edge_of_reach_stay_finite(reach_fraction, direction):
    # length 1: at q = 0 straight along x, every hinge axis perpendicular to it (singular)
    fig = _chain()
    kin = kinematics(fig)
    q = np.zeros(fig.dof)
    J = kin.jacobian(q, "tip")[:3]
    assert np.linalg.matrix_rank(J, tol=1e-10) == 2  # no motion along the chain: singular
    for kind in ("position", "line"):
        problem = _problem(kind)
        target = (
            reach_fraction * np.array([1.0, 0.0, 0.0])
            if kind == "position"
            else reach_fraction * direction
        )
        goal = (
            PositionGoal("tip", tuple(target))
            if kind == "position"
            else LineGoal("tip", tuple(target), tuple(direction))
        )
        p = problem.pack([goal])
        _assert_finite_everywhere(problem, q, p)
        edge = fig.random_q(int(1e6 * reach_fraction) % 1000)
        _assert_finite_everywhere(problem, edge, p)


@pytest.mark.parametrize("solver", ["ipopt", "dls", "zhao-badler", "nlopt-slsqp", "ccd", "fabrik"])
@pytest.mark.parametrize("distance", [0.5, 1.0, 1.5])
def test_solves_from_the_singular_stretched_pose_return_finite_joints(solver, distance):
    # the target along the chain: at q = 0 the gradient vanishes (a stationary point of the
    # objective); beyond reach (1.5) there is no exact solution
    fig = _chain()
    problem = build_problem(fig, [PositionGoal("tip", (distance, 0.0, 0.0))])
    result = solve(problem, solver, {"max_iter": 100}, q0=np.zeros(fig.dof))
    assert np.all(np.isfinite(result.q)) and math.isfinite(result.goal_errors[0]["position"])
    assert result.goal_errors[0]["position"] >= max(0.0, distance - 1.0) - 1e-12


@SETTINGS
@given(directions, st.integers(-8, 3), st.floats(-math.pi, math.pi))
def test_axes_of_any_nonzero_length_are_normalised_and_zero_ones_refused(axis, exponent, angle):
    scaled = axis * 10.0**exponent
    fig = Figure(
        "a", (Joint("j", None, "revolute", (tuple(scaled),)),), (Site("s", "j", (0.3, -0.2, 0.5)),)
    )
    R = kinematics(fig).pose([angle], "s")[:3, :3]
    np.testing.assert_allclose(R, Rotation.from_rotvec(axis * angle).as_matrix(), atol=1e-14)
    with pytest.raises(FigureError, match="axis 0 is zero"):
        Joint("j", None, "revolute", ((0.0, 0.0, 0.0),))
    with pytest.raises(GoalError, match="non-zero direction"):
        LineGoal("tip", (0.0, 0.0, 0.0), tuple(axis * 1e-13))


@SETTINGS
@given(seeds, directions)
def test_parallel_axes_are_rank_deficient_but_finite(seed, target_direction):
    # two hinges about the same z axis at the same point, then a link: their columns are equal
    fig = Figure(
        "parallel",
        (revolute("a", None, "zz"), revolute("b", "a", "y", xyz=(0.5, 0, 0))),
        (Site("tip", "b", (0.4, 0.0, 0.0)),),
    )
    q = fig.random_q(seed)
    J = kinematics(fig).jacobian(q, "tip")
    np.testing.assert_allclose(J[:, 0], J[:, 1], atol=1e-14)
    problem = build_problem(
        fig, [PoseGoal.from_quat("tip", tuple(0.6 * target_direction), (1, 0, 0, 0))]
    )
    _assert_finite_everywhere(problem, q, problem.p0)
    result = solve(problem, "dls", {"max_iter": 30}, q0=q)
    assert np.all(np.isfinite(result.q))
