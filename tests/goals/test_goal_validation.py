"""Bad goal input is a GoalError at construction, naming the goal and what is wrong."""

from __future__ import annotations

import math

import pytest

from nlpik.errors import GoalError, NlpikError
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

X, Y = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)
NAN, INF = math.nan, math.inf


def test_goal_error_is_an_nlpik_error_and_a_value_error():
    assert issubclass(GoalError, NlpikError) and issubclass(GoalError, ValueError)


@pytest.mark.parametrize(
    "make,message",
    [
        (
            lambda: PositionGoal("tip", (0.0, NAN, 0.0)),
            r"position:tip: target must be finite; got \[0\.0, nan, 0\.0\]",
        ),
        (lambda: PositionGoal("tip", (0.0, INF, 0.0)), r"position:tip: target must be finite"),
        (lambda: PoseGoal("tip", (INF, 0, 0), X, Y), r"pose:tip: target must be finite"),
        (lambda: OrientationGoal("tip", (NAN, 0, 0), Y), r"orientation:tip: x_axis must be finite"),
        (lambda: AimGoal("eyes", (1, 2, NAN)), r"aim:eyes: target must be finite"),
        (lambda: LineGoal("tip", (NAN, 0, 0), X), r"line:tip: point must be finite"),
        (lambda: LineGoal("tip", (0, 0, 0), (INF, 0, 0)), r"line:tip: direction must be finite"),
        (lambda: PlaneGoal("tip", (0, 0, 0), (0, NAN, 1)), r"plane:tip: normal must be finite"),
        (lambda: HalfSpaceGoal("tip", (0, INF, 0), X), r"halfspace:tip: point must be finite"),
        (lambda: BoxRegionGoal("tip", (0, 0, NAN), (1, 1, 1)), r"box:tip: lower must be finite"),
        (lambda: PostureGoal((0.0, NAN)), r"posture goal: reference must be a finite joint vector"),
        (lambda: PostureGoal((0.0, 1.0), (1.0, INF)), r"stiffness must be finite and >= 0"),
    ],
)
def test_non_finite_targets_are_rejected(make, message):
    with pytest.raises(GoalError, match=message):
        make()


@pytest.mark.parametrize(
    "make,message",
    [
        (lambda: PositionGoal("tip", (0, 0)), r"target must have 3 numbers; got 2"),
        (lambda: PositionGoal("tip", "abc"), r"target must be 3 numbers; got 'abc'"),
        (lambda: AimGoal("eyes", (1, 0, 0), axis=(0, 0, 0)), r"axis must be a non-zero direction"),
        (lambda: PlaneGoal("tip", (0, 0, 0), (0, 0, 0)), r"normal must be a non-zero direction"),
        (
            lambda: BoxRegionGoal("tip", (0, 0, 1), (1, 1, 0)),
            r"lower corner .* must be <= upper corner",
        ),
        (lambda: PositionGoal("", (0, 0, 0)), r"position goal: site must be a site name; got ''"),
        (lambda: PositionGoal(None, (0, 0, 0)), r"site must be a site name; got None"),
        (lambda: PostureGoal(()), r"reference must be a finite joint vector"),
    ],
)
def test_malformed_vectors_and_sites_are_rejected(make, message):
    with pytest.raises(GoalError, match=message):
        make()


@pytest.mark.parametrize(
    "x,y,message",
    [
        ((1.0, 0.0, 0.0), (1.0, 0.0, 0.0), r"x·y = 1"),  # parallel
        ((1.0, 0.0, 0.0), (0.1, 1.0, 0.0), r"\|y\| = 1\.00499"),  # not unit, not orthogonal
        ((2.0, 0.0, 0.0), (0.0, 1.0, 0.0), r"\|x\| = 2"),  # not unit
        ((0.6, 0.8, 0.0), (0.0, 0.0, 0.5), r"\|y\| = 0\.5"),
    ],
)
def test_axes_that_are_not_orthonormal_are_rejected(x, y, message):
    for make in (lambda: OrientationGoal("tip", x, y), lambda: PoseGoal("tip", (0, 0, 0), x, y)):
        with pytest.raises(GoalError, match="x_axis and y_axis must be orthonormal.*" + message):
            make()


def test_orthonormal_axes_are_accepted():
    g = OrientationGoal("tip", (0.6, 0.8, 0.0), (0.0, 0.0, -1.0))
    assert g.x_axis == (0.6, 0.8, 0.0) and g.y_axis == (0.0, 0.0, -1.0)


@pytest.mark.parametrize("w", [-1.0, -1e-9, NAN, INF, "heavy"])
def test_bad_weights_are_rejected_for_every_kind(w):
    makers = [
        lambda: PositionGoal("tip", (0, 0, 0), w),
        lambda: OrientationGoal("tip", X, Y, w),
        lambda: PoseGoal("tip", (0, 0, 0), X, Y, w),
        lambda: AimGoal("tip", (1, 0, 0), w),
        lambda: LineGoal("tip", (0, 0, 0), X, w),
        lambda: PlaneGoal("tip", (0, 0, 0), X, w),
        lambda: HalfSpaceGoal("tip", (0, 0, 0), X, w),
        lambda: BoxRegionGoal("tip", (0, 0, 0), (1, 1, 1), w),
        lambda: PostureGoal((0.0,), 1.0, w),
    ]
    for make in makers:
        with pytest.raises(GoalError, match="weight must be"):
            make()


def test_negative_scale_and_stiffness_are_rejected():
    with pytest.raises(GoalError, match=r"orientation:tip: scale factors must be >= 0"):
        OrientationGoal("tip", X, Y, 1.0, (-0.1, 1.0))
    with pytest.raises(GoalError, match=r"pose:tip: scale factors must be >= 0"):
        PoseGoal("tip", (0, 0, 0), X, Y, 1.0, (1.0, -1.0))
    with pytest.raises(GoalError, match=r"stiffness must be finite and >= 0"):
        PostureGoal((0.0, 0.0), (1.0, -1.0))


def test_quaternions_must_be_unit_and_given_alone():
    with pytest.raises(
        GoalError, match=r"quaternion must be unit length \(w, x, y, z\); \|q\| = 2"
    ):
        OrientationGoal.from_quat("tip", (2.0, 0.0, 0.0, 0.0))
    with pytest.raises(GoalError, match=r"quaternion \(w, x, y, z\) must have 4 numbers; got 3"):
        PoseGoal.from_quat("tip", (0, 0, 0), (1.0, 0.0, 0.0))
    with pytest.raises(GoalError, match=r"quaternion \(w, x, y, z\) must be finite"):
        PoseGoal.from_quat("tip", (0, 0, 0), (NAN, 0.0, 0.0, 0.0))
