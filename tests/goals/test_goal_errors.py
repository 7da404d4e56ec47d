"""Per-goal error measures [m, rad] against scipy's rotations and closed-form distances."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nlpik.figure import humanoid
from nlpik.goals import (
    ERROR_UNITS,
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

SEEDS = range(8)


def _random_frame(seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return Rotation.random(random_state=seed).as_matrix(), rng.normal(size=3)


@pytest.mark.parametrize("seed", SEEDS)
def test_orientation_error_is_scipy_geodesic_angle(seed):
    R, p = _random_frame(seed)
    Rg = Rotation.random(random_state=1000 + seed)
    goal = OrientationGoal("s", tuple(Rg.as_matrix()[:, 0]), tuple(Rg.as_matrix()[:, 1]))
    expected = (Rg.inv() * Rotation.from_matrix(R)).magnitude()
    assert goal.errors(R, p, None)["orientation"] == pytest.approx(expected, rel=1e-9, abs=1e-12)
    pose = PoseGoal("s", (0.0, 0.0, 0.0), goal.x_axis, goal.y_axis)
    assert pose.errors(R, p, None)["orientation"] == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert pose.errors(R, p, None)["position"] == pytest.approx(np.linalg.norm(p), rel=1e-12)


@pytest.mark.parametrize("angle", [1e-12, 1e-9, 1e-6, 1e-3, 1.0, 3.0, np.pi - 1e-6])
def test_orientation_error_is_accurate_near_identity_and_half_turn(angle):
    Rg = Rotation.random(random_state=3)
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    R = (Rg * Rotation.from_rotvec(angle * axis)).as_matrix()
    goal = OrientationGoal("s", tuple(Rg.as_matrix()[:, 0]), tuple(Rg.as_matrix()[:, 1]))
    assert goal.errors(R, np.zeros(3), None)["orientation"] == pytest.approx(
        angle, rel=1e-6, abs=1e-15
    )


@pytest.mark.parametrize("angle", [1e-12, 1e-9, 1e-6, 0.5, 2.0, np.pi - 1e-6])
def test_aim_error_is_the_angle_between_axis_and_target_direction(angle):
    R, p = _random_frame(int(angle * 1e3) % 97)
    axis = np.array([0.0, 1.0, 0.0])
    a = R @ axis
    perp = np.cross(a, [1.0, 2.0, 3.0])
    perp /= np.linalg.norm(perp)
    d = np.cos(angle) * a + np.sin(angle) * perp  # unit direction at ``angle`` from a
    goal = AimGoal("s", tuple(p + 1.7 * d), axis=tuple(axis))
    assert goal.errors(R, p, None)["aim"] == pytest.approx(angle, rel=1e-6, abs=1e-15)


@pytest.mark.parametrize("seed", SEEDS)
def test_distance_errors_are_closed_form_distances(seed):
    R, p = _random_frame(seed)
    rng = np.random.default_rng(seed)
    a, u = rng.normal(size=3), rng.normal(size=3)
    un = u / np.linalg.norm(u)
    assert PositionGoal("s", tuple(a)).errors(R, p, None)["position"] == pytest.approx(
        np.linalg.norm(a - p)
    )
    # line: |(p − a) × û|
    assert LineGoal("s", tuple(a), tuple(u)).errors(R, p, None)["distance"] == pytest.approx(
        np.linalg.norm(np.cross(p - a, un)), rel=1e-10
    )
    # plane: |n̂·(p − a)|
    assert PlaneGoal("s", tuple(a), tuple(u)).errors(R, p, None)["distance"] == pytest.approx(
        abs(un @ (p - a)), rel=1e-10
    )
    # half-space: the signed distance when outside, 0 inside
    s = un @ (p - a)
    assert HalfSpaceGoal("s", tuple(a), tuple(u)).errors(R, p, None)["distance"] == pytest.approx(
        max(0.0, s)
    )
    assert HalfSpaceGoal("s", tuple(a), tuple(-u)).errors(R, p, None)["distance"] == pytest.approx(
        max(0.0, -s)
    )
    # box: Euclidean distance to the nearest point of the box
    lo = a - np.abs(rng.normal(size=3)) * 0.5
    hi = a + np.abs(rng.normal(size=3)) * 0.5
    box = BoxRegionGoal("s", tuple(lo), tuple(hi))
    assert box.errors(R, p, None)["distance"] == pytest.approx(
        np.linalg.norm(p - np.clip(p, lo, hi)), rel=1e-12
    )
    assert box.errors(R, np.clip(p, lo, hi), None)["distance"] == 0.0


def test_error_keys_have_units():
    R, p = _random_frame(0)
    goals = [
        PositionGoal("s", (0, 0, 0)),
        OrientationGoal("s", (1, 0, 0), (0, 1, 0)),
        PoseGoal("s", (0, 0, 0), (1, 0, 0), (0, 1, 0)),
        AimGoal("s", (1, 1, 1)),
        LineGoal("s", (0, 0, 0), (1, 0, 0)),
        PlaneGoal("s", (0, 0, 0), (0, 0, 1)),
        HalfSpaceGoal("s", (0, 0, 0), (0, 0, 1)),
        BoxRegionGoal("s", (0, 0, 0), (1, 1, 1)),
    ]
    for g in goals:
        errs = g.errors(R, p, None)
        assert errs and set(errs) <= set(ERROR_UNITS)
    assert PostureGoal((0.0, 0.0)).errors(None, None, np.zeros(2)) == {}


def test_problem_goal_errors_recompute_fk_for_every_goal():
    fig = humanoid()
    q = fig.random_q(4)
    P, R = kinematics(fig).sites(q)
    rng = np.random.default_rng(4)
    Rg = Rotation.random(random_state=4)
    targets = {s: rng.normal(size=3) for s in ("left_hand", "right_foot", "eyes")}
    goals = [
        PositionGoal("left_hand", tuple(targets["left_hand"])),
        OrientationGoal("right_foot", tuple(Rg.as_matrix()[:, 0]), tuple(Rg.as_matrix()[:, 1])),
        AimGoal("eyes", tuple(targets["eyes"])),
        PostureGoal(tuple(fig.rest)),
    ]
    errs = build_problem(fig, goals).goal_errors(q)
    i, j, k = (fig.site_index[s] for s in ("left_hand", "right_foot", "eyes"))
    assert errs[0]["position"] == pytest.approx(np.linalg.norm(targets["left_hand"] - P[i]))
    assert errs[1]["orientation"] == pytest.approx(
        (Rg.inv() * Rotation.from_matrix(R[j])).magnitude()
    )
    d = targets["eyes"] - P[k]
    gaze = R[k][:, 0]
    assert errs[2]["aim"] == pytest.approx(np.arctan2(np.linalg.norm(np.cross(gaze, d)), gaze @ d))
    assert errs[3] == {}


def _frames(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    R = Rotation.random(n, random_state=seed).as_matrix()
    return R, np.random.default_rng(seed).normal(size=(n, 3))


def test_errors_at_many_frames_are_the_independent_measures_at_each():
    """errors_many at 25 frames against scipy's angles and closed-form distances per frame."""
    n = 25
    R, p = _frames(n, 11)
    rng = np.random.default_rng(111)  # not the frames' stream
    a, u = rng.normal(size=3), rng.normal(size=3)
    un = u / np.linalg.norm(u)
    Rg = Rotation.random(random_state=12)
    lo, hi = a - 0.4, a + np.array([0.3, 0.5, 0.7])
    axis = np.array([0.0, 0.6, 0.8])
    t = rng.normal(size=3)
    Rs = Rotation.from_matrix(R)
    angle = (Rg.inv() * Rs).magnitude()
    gaze = R @ axis
    to_t = t - p
    expected = {
        PositionGoal("s", tuple(a)): {"position": np.linalg.norm(p - a, axis=1)},
        OrientationGoal("s", tuple(Rg.as_matrix()[:, 0]), tuple(Rg.as_matrix()[:, 1])): {
            "orientation": angle
        },
        PoseGoal("s", tuple(a), tuple(Rg.as_matrix()[:, 0]), tuple(Rg.as_matrix()[:, 1])): {
            "position": np.linalg.norm(p - a, axis=1),
            "orientation": angle,
        },
        AimGoal("s", tuple(t), axis=tuple(axis)): {
            "aim": [
                np.arccos(np.clip(g @ d / np.linalg.norm(d), -1, 1))
                for g, d in zip(gaze, to_t, strict=True)
            ]
        },
        LineGoal("s", tuple(a), tuple(u)): {
            "distance": np.linalg.norm(np.cross(p - a, un), axis=1)
        },
        PlaneGoal("s", tuple(a), tuple(u)): {"distance": np.abs((p - a) @ un)},
        HalfSpaceGoal("s", tuple(a), tuple(u)): {"distance": np.maximum(0.0, (p - a) @ un)},
        BoxRegionGoal("s", tuple(lo), tuple(hi)): {
            "distance": np.linalg.norm(p - np.clip(p, lo, hi), axis=1)
        },
    }
    for goal, want in expected.items():
        got = goal.errors_many(R, p, np.zeros((n, 2)))
        assert set(got) == set(want), goal.kind
        for k, v in want.items():
            assert got[k].shape == (n,)
            np.testing.assert_allclose(got[k], v, rtol=1e-7, atol=1e-12, err_msg=goal.kind)
    assert PostureGoal((0.0, 0.0)).errors_many(None, None, np.zeros((n, 2))) == {}


def test_aim_error_at_many_frames_is_zero_on_the_target():
    R, p = _frames(3, 5)
    goal = AimGoal("s", tuple(p[1]))
    assert goal.errors_many(R, p, np.zeros((3, 1)))["aim"][1] == 0.0


def test_a_kind_without_its_own_errors_many_is_measured_frame_by_frame():
    """The default errors_many calls errors once per frame (a kind registered elsewhere)."""

    class Height(PositionGoal):
        def errors(self, R, p, q):
            return {"distance": abs(float(p[2]) - self.target[2]), "position": float(q[0])}

    Height.errors_many = PositionGoal.__mro__[1].errors_many  # the base class's default
    R, p = _frames(4, 2)
    q = np.arange(8.0).reshape(4, 2)
    got = Height("s", (0.0, 0.0, 0.5)).errors_many(R, p, q)
    np.testing.assert_allclose(got["distance"], np.abs(p[:, 2] - 0.5))
    np.testing.assert_allclose(got["position"], q[:, 0])
