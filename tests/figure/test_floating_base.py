"""Ball joints and floating bases, against scipy's rotation vectors and independent FK.

FK against scipy's rotation vectors and an independent FK of a URDF written here, Jacobians against
finite differences at v = 0 and near |v| = π, the conversions, the TOML round trip, the loaders'
options, and a whole-body IK from a start where Euler angles lock.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nlpik.errors import FigureError, FileFormatError
from nlpik.figure import (
    Figure,
    Joint,
    Site,
    ball,
    ball_coordinates,
    ball_turn,
    humanoid,
    joint_rotation,
    load_figure,
    revolute,
    sample_path,
    save_figure,
    with_floating_base,
)
from nlpik.figure.urdf import load_urdf
from nlpik.goals import PoseGoal, PositionGoal
from nlpik.kinematics.fk import kinematics
from nlpik.problem.builder import build_problem
from nlpik.solvers import get_solver, solve, solver_names
from nlpik.spatial import rotvec_nearest

ARM = """<robot name="arm"><link name="base"/><link name="l1"/><link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0.1 0 0.2" rpy="0 0.3 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2"/></joint>
  <joint name="j2" type="fixed"><parent link="l1"/><child link="tool"/>
    <origin xyz="0.3 0 0"/></joint>
</robot>"""


def _frame(R: np.ndarray, p) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def _ball_figure(quat=(1.0, 0.0, 0.0, 0.0)) -> Figure:
    """A ball joint 0.2 m up (its frame turned by ``quat``) carrying a 0.5 m link."""
    return Figure(
        "ball-arm",
        (ball("b", None, xyz=(0, 0, 0.2), quat=quat),),
        (Site("tip", "b", (0.5, 0.1, 0.0)),),
    )


# ---- the ball joint --------------------------------------------------------------------------
def test_ball_joint_fk_is_the_exponential_map():
    quat = Rotation.from_euler("xyz", [0.3, -0.2, 0.9]).as_quat(scalar_first=True)
    fig = _ball_figure(tuple(quat))
    assert fig.dof == 3 and fig.dof_names == ("b[0]", "b[1]", "b[2]")
    np.testing.assert_array_equal(fig.lower, -np.pi)
    np.testing.assert_array_equal(fig.upper, np.pi)
    kin = kinematics(fig)
    R0 = Rotation.from_quat(quat, scalar_first=True).as_matrix()
    rng = np.random.default_rng(0)
    for v in [
        np.zeros(3),
        [1e-9, -2e-9, 0.0],
        [0.0, 0.0, np.pi],
        *rng.uniform(-np.pi, np.pi, (20, 3)),
    ]:
        R = R0 @ Rotation.from_rotvec(v).as_matrix()
        expected = _frame(R, np.array([0, 0, 0.2]) + R @ [0.5, 0.1, 0.0])
        np.testing.assert_allclose(kin.pose(v, "tip"), expected, atol=1e-14)


@pytest.mark.parametrize(
    "v",
    [
        (0.0, 0.0, 0.0),
        (1e-7, -3e-8, 2e-7),
        # |v|² = 0.0108: just above the switch from the series to the closed form
        (0.06, 0.06, 0.06),
        (0.07, 0.07, 0.0),  # |v|² = 0.0098: just below it
        (np.pi - 1e-3, 0.0, 0.0),
        tuple(np.array([1.0, -2.0, 0.5]) / math.sqrt(5.25) * (np.pi - 1e-6)),
        # just past π, still regular
        tuple(np.array([0.3, 0.4, -0.2]) / math.sqrt(0.29) * (np.pi + 0.05)),
    ],
)
def test_ball_jacobian_matches_finite_differences_from_zero_to_beyond_pi(v):
    fig = _ball_figure((0.9, 0.1, -0.3, 0.2))
    kin = kinematics(fig)
    v = np.array(v)
    h = 1e-6
    fd = np.column_stack(
        [
            (kin.end_effector(v + h * e, "tip") - kin.end_effector(v - h * e, "tip")) / (2 * h)
            for e in np.eye(3)
        ]
    )
    J = kin.jacobian(v, "tip")
    assert np.all(np.isfinite(J))
    np.testing.assert_allclose(J, fd, atol=2e-9)


def test_ball_objective_gradient_and_hessian_are_finite_and_right_at_zero():
    fig = _ball_figure()
    target = kinematics(fig).pose([0.4, -0.2, 0.3], "tip")
    problem = build_problem(fig, [PoseGoal.from_matrix("tip", target)])
    for v in (np.zeros(3), np.full(3, 1e-12)):
        f, g = (np.asarray(a).ravel() for a in problem.grad_fn(v, problem.p0))
        H = np.asarray(problem.hess_fn(v, problem.p0, 1.0, np.zeros(0)))
        assert np.all(np.isfinite(f)) and np.all(np.isfinite(g)) and np.all(np.isfinite(H))
        h = 1e-5

        def grad(x):
            return np.asarray(problem.grad_fn(x, problem.p0)[1]).ravel()

        fd = np.column_stack([(grad(v + h * e) - grad(v - h * e)) / (2 * h) for e in np.eye(3)])
        np.testing.assert_allclose(H, fd, atol=1e-7)


def test_ball_joint_has_no_gimbal_lock_inside_its_box():
    # The angular-velocity Jacobian of exp([v]×) has singular values 1 and 2 sin(θ/2)/θ (twice),
    # θ = |v|: at least 2/π on |v| <= π, where Euler angles reach rank 2.
    fig = Figure("b", (ball("b", None),), (Site("s", "b"),))
    kin = kinematics(fig)
    rng = np.random.default_rng(1)
    for v in [np.zeros(3), *(rng.normal(size=(30, 3)))]:
        v = v / max(np.linalg.norm(v), 1e-300) * rng.uniform(0, np.pi) if np.any(v) else v
        J = kin.jacobian(v, "s")[3:9]  # d(x-axis, y-axis)/dv
        R = Rotation.from_rotvec(v).as_matrix()
        # ω from d(columns): dx = ω × x, dy = ω × y  ->  stack [-[x]×; -[y]×] ω

        def skew(a):
            return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])

        W = np.linalg.lstsq(np.vstack([-skew(R[:, 0]), -skew(R[:, 1])]), J, rcond=None)[0]
        theta = np.linalg.norm(v)
        expected = sorted([1.0, *[2 * math.sin(theta / 2) / theta if theta > 0 else 1.0] * 2])
        np.testing.assert_allclose(sorted(np.linalg.svd(W, compute_uv=False)), expected, atol=1e-9)


def test_ball_limits_must_stay_inside_the_regular_region():
    assert Joint("b", None, "ball", lower=-1.0, upper=2.0).upper == (2.0, 2.0, 2.0)
    with pytest.raises(FigureError, match=r"\|v\| < 2π"):
        Joint("b", None, "ball", lower=-4.0, upper=4.0)
    with pytest.raises(FigureError, match="takes no axes"):
        Joint("b", None, "ball", axes=((1.0, 0.0, 0.0),))


# ---- conversions -----------------------------------------------------------------------------
def test_ball_coordinates_invert_the_joint_rotation_like_scipy():
    j = Joint("b", None, "ball")
    rng = np.random.default_rng(2)
    Rs = Rotation.random(50, random_state=3)
    v = ball_coordinates(Rs.as_matrix())
    np.testing.assert_allclose(v, Rs.as_rotvec(), atol=1e-12)  # both pick |v| <= π
    for vi, R in zip(v, Rs.as_matrix(), strict=True):
        np.testing.assert_allclose(joint_rotation(j, vi), R, atol=1e-14)
    # near a half turn and near the identity, where arccos-based logs lose digits
    for angle in (np.pi - 1e-9, 1e-9, 0.0):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        np.testing.assert_allclose(
            ball_coordinates(Rotation.from_rotvec(angle * axis).as_matrix()),
            angle * axis,
            atol=2e-9 if angle > 3 else 1e-18,
        )


def test_nearest_coordinates_keep_a_motion_continuous_through_a_half_turn():
    # a turn about z from 0 to 1.5π: the principal vectors jump at π, the nearest ones do not
    angles = np.linspace(0, 1.5 * np.pi, 61)
    Rs = Rotation.from_rotvec(np.outer(angles, [0, 0, 1])).as_matrix()
    principal = ball_coordinates(Rs)
    assert np.max(np.abs(np.diff(principal[:, 2]))) > np.pi  # the jump
    prev = np.zeros(3)
    out = []
    for R in Rs:
        prev = ball_coordinates(R, near=prev)
        out.append(prev)
    np.testing.assert_allclose(np.array(out)[:, 2], angles, atol=1e-12)
    np.testing.assert_allclose(rotvec_nearest(np.zeros(3), [0, 0, 6.0]), [0, 0, 2 * np.pi])


def test_ball_turn_is_a_turn_about_the_joint_frame_axis():
    v = np.array([0.4, -1.1, 2.0])
    for axis in range(3):
        e = np.eye(3)[axis]
        expected = (Rotation.from_rotvec(0.7 * e) * Rotation.from_rotvec(v)).as_matrix()
        np.testing.assert_allclose(
            Rotation.from_rotvec(ball_turn(v, axis, 0.7)).as_matrix(), expected, atol=1e-14
        )
    revolute_joint = revolute("r", None, "zx")
    np.testing.assert_allclose(
        joint_rotation(revolute_joint, [0.3, -0.5]),
        Rotation.from_euler("ZX", [0.3, -0.5]).as_matrix(),
        atol=1e-15,
    )


# ---- floating bases --------------------------------------------------------------------------
def test_urdf_on_a_floating_base_matches_an_independent_fk():
    fig = load_urdf(ARM, floating_base=True)
    assert fig.name == "arm-floating" and fig.meta["floating_base"]
    assert fig.dof_names == (
        "root_xyz[0]",
        "root_xyz[1]",
        "root_xyz[2]",
        "root_rot[0]",
        "root_rot[1]",
        "root_rot[2]",
        "j1",
    )
    assert fig.site("base").parent == "root_rot" and fig.joint("j1").parent == "root_rot"
    kin = kinematics(fig)
    rng = np.random.default_rng(4)
    for _ in range(10):
        t, v, a = rng.uniform(-1, 1, 3), rng.uniform(-np.pi, np.pi, 3), rng.uniform(-2, 2)
        q = np.concatenate([t, v, [a]])
        Rb = Rotation.from_rotvec(v).as_matrix()
        T_base = _frame(Rb, t)
        R1 = (
            Rotation.from_euler("xyz", [0, 0.3, 0]).as_matrix()
            @ Rotation.from_euler("z", a).as_matrix()
        )
        T_l1 = T_base @ _frame(R1, [0.1, 0, 0.2])
        np.testing.assert_allclose(kin.pose(q, "base"), T_base, atol=1e-13)
        np.testing.assert_allclose(
            kin.pose(q, "tool"), T_l1 @ _frame(np.eye(3), [0.3, 0, 0]), atol=1e-13
        )


def test_floating_base_from_every_loader_and_refused_twice_or_for_bvh(tmp_path):
    fixed_fig = load_urdf(ARM)
    assert load_figure("chain-3", floating_base=True).dof == 3 + 6
    assert load_figure("humanoid", floating_base=True).dof == humanoid().dof + 6
    assert load_figure("humanoid-hands", floating_base=True).name == "humanoid-hands-floating"
    path = save_figure(fixed_fig, tmp_path / "arm.toml")
    assert load_figure(path, floating_base=True).dof == fixed_fig.dof + 6
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(ARM)
    assert load_figure(urdf, floating_base=True).joints == load_urdf(ARM, floating_base=True).joints
    with pytest.raises(FigureError, match="already has a floating base"):
        with_floating_base(load_figure("humanoid", floating_base=True))
    with pytest.raises(
        FigureError, match="takes no option 'floating_base'.*own position and rotation channels"
    ):
        load_figure(sample_path("walk.bvh"), floating_base=True)
    with pytest.raises(
        FigureError, match="takes no option 'floting_base' \\(did you mean 'floating_base'\\?\\)"
    ):
        load_figure(urdf, floting_base=True)
    with pytest.raises(FileFormatError, match="already has a joint 'root_xyz'"):
        load_urdf(ARM.replace('name="j2"', 'name="root_xyz"'), floating_base=True)


def test_floating_figures_round_trip_through_toml(tmp_path):
    for fig in (humanoid(root="floating"), load_urdf(ARM, floating_base=True)):
        back = load_figure(save_figure(fig, tmp_path / f"{fig.name}.toml"))
        assert back.joints == fig.joints and back.sites == fig.sites
        assert back.joint("root_rot").type == "ball"
        q = fig.random_q(5)
        np.testing.assert_array_equal(kinematics(back).sites(q)[0], kinematics(fig).sites(q)[0])


def test_whole_body_ik_with_feet_planted_from_a_start_where_euler_angles_lock():
    fig = humanoid(root="floating")
    kin = kinematics(fig)
    rest = fig.rest
    feet = [PoseGoal.from_matrix(f, kin.pose(rest, f)) for f in ("left_foot", "right_foot")]
    hands = [
        PositionGoal("left_hand", (0.35, 0.25, 1.25)),
        PositionGoal("right_hand", (0.30, -0.30, 0.90)),
    ]
    problem = build_problem(fig, hands, constraints=feet)  # feet planted: hard pose goals
    start = Rotation.from_euler("ZY", [90, 90], degrees=True)  # 90° about z, then about the new y
    q0 = rest.copy()
    q0[3:6] = start.as_rotvec()
    np.testing.assert_allclose(kin.pose(q0, "pelvis")[:3, :3], start.as_matrix(), atol=1e-14)
    # z-y-x Euler angles (90°, 90°, 0) describe this start, and there their Jacobian loses a rank
    euler_root = revolute("root_rot", "root_xyz", "zyx", lower=-math.pi, upper=math.pi)
    euler = Figure("euler", (fig.joints[0], euler_root, *fig.joints[2:]), fig.sites)
    qe = q0.copy()
    qe[3:6] = [np.pi / 2, np.pi / 2, 0.0]
    np.testing.assert_allclose(
        kinematics(euler).pose(qe, "pelvis")[:3, :3], start.as_matrix(), atol=1e-14
    )
    sv_euler = np.linalg.svd(kinematics(euler).jacobian(qe, "pelvis")[3:, 3:6], compute_uv=False)
    sv_ball = np.linalg.svd(kin.jacobian(q0, "pelvis")[3:, 3:6], compute_uv=False)
    assert sv_euler.min() < 1e-12 and sv_ball.min() > 0.5
    result = solve(problem, "ipopt", q0=q0)
    assert result.success, result.message
    for foot in ("left_foot", "right_foot"):
        np.testing.assert_allclose(kin.pose(result.q, foot), kin.pose(rest, foot), atol=1e-6)
    assert np.linalg.norm(kin.pose(result.q, "left_hand")[:3, 3] - hands[0].target) < 1e-3
    # the pelvis moved: the whole body turned back from its start
    assert np.linalg.norm(result.q[3:6] - q0[3:6]) > 0.5


@pytest.mark.parametrize("solver", ["ccd", "fabrik"])
def test_geometric_baselines_turn_a_floating_base(solver):
    fig = load_figure("chain-4", floating_base=True)
    kin = kinematics(fig)
    q_goal = fig.random_q(6)
    q_goal[:3] = [0.2, -0.1, 0.3]
    target = kin.pose(q_goal, "tip")[:3, 3]
    problem = build_problem(
        fig,
        [
            PositionGoal("tip", tuple(target)),
            PositionGoal("mid", tuple(kin.pose(q_goal, "mid")[:3, 3])),
        ],
    )
    result = solve(problem, solver, {"max_iter": 500})
    assert result.success, (result.status, result.goal_errors)
    assert np.all(result.q[3:6] >= -np.pi) and np.all(result.q[3:6] <= np.pi)


def _floating_chain_problem():
    fig = load_figure("chain-3", floating_base=True)
    kin = kinematics(fig)
    q_goal = fig.random_q(1)
    q_goal[:3] = [0.3, -0.2, 0.1]
    goals = [PositionGoal(s, tuple(kin.pose(q_goal, s)[:3, 3])) for s in ("tip", "base")]
    return build_problem(fig, goals)


FLOATING = _floating_chain_problem()
SOLVES_IT = {
    "ipopt",
    "sqpmethod",
    "sqp-gauss-newton",
    "fatrop",
    "nlopt-slsqp",
    "nlopt-lbfgs",
    "zhao-badler",
    "dls",
    "ccd",
    "fabrik",
    "restarts",
}


AVAILABLE = sorted(n for n in solver_names() if get_solver(n).available()[0])


@pytest.mark.parametrize("solver", AVAILABLE)
def test_every_back_end_takes_a_floating_base(solver):
    result = solve(FLOATING, solver, {"max_iter": 500, "time_limit": 5.0})
    assert result.status.value != "error", result.message
    assert np.all(np.isfinite(result.q))
    if solver in SOLVES_IT:
        assert result.success, (result.status, result.goal_errors)
