"""The residual Jacobian from the joint axes against central finite differences of the residual.

The reference is the residual the problem was built with, evaluated numerically and differenced;
the joint-axis Jacobian never sees it.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from finite_differences import central_jacobian

from nlpik.figure import Figure, builtin_figure
from nlpik.figure.builtin import humanoid
from nlpik.figure.joint import Site, prismatic, revolute
from nlpik.goals import PostureGoal
from nlpik.goals.targets import random_reachable_goals
from nlpik.kinematics import kinematics
from nlpik.problem import build_problem
from nlpik.problem.jacobian import geometric, residual_factors, residual_jacobian


def slider_arm() -> Figure:
    """A rail (prismatic, two axes) carrying a 3-axis wrist, a prismatic extension and a hinge."""
    joints = (
        prismatic("rail", None, "xy", lower=-1.0, upper=1.0),
        revolute("wrist", "rail", "zyx", xyz=(0.1, 0.0, 0.3), lower=-2.5, upper=2.5),
        prismatic("extend", "wrist", "x", xyz=(0.2, 0.0, 0.0), lower=0.0, upper=0.4),
        revolute("hinge", "extend", "y", xyz=(0.3, 0.05, 0.0), quat=(0.9, 0.1, 0.3, 0.3)),
    )
    sites = (
        Site("tool", "hinge", (0.15, 0.02, -0.04), (0.8, 0.2, -0.1, 0.4)),
        Site("elbow", "wrist", (0.05, 0.0, 0.0)),
        Site("world", None, (0.3, 0.1, 0.0)),
    )
    return Figure("slider-arm", joints, sites)


def _check(pr, q, atol=1e-6):
    r_fn = ca.Function("r", [pr.x, pr.p], [pr.residual])
    r_sym, J_sym = residual_jacobian(pr)
    got = ca.Function("rj", [pr.x, pr.p], [r_sym, J_sym])
    r, J = (np.asarray(a) for a in got(q, pr.p0))
    np.testing.assert_allclose(r.ravel(), np.asarray(r_fn(q, pr.p0)).ravel(), atol=1e-12)
    reference = central_jacobian(lambda th: r_fn(th, pr.p0), q)
    assert np.abs(reference).max() > 1e-2  # the goals depend on the joints
    np.testing.assert_allclose(J, reference, atol=atol)


CASES = [
    ("chain-7", ["pose:tip", "position:mid", "aim:tip"]),
    ("humanoid", ["pose:left_hand", "orientation:head_top", "line:right_hand", "plane:left_foot"]),
    ("octopus-2x4", ["position:arm0_tip", "box:arm1_tip", "halfspace:arm0_tip"]),
    ("panda", ["pose:panda_hand_tcp"]),
]


@pytest.mark.parametrize(("name", "template"), CASES)
def test_joint_axis_jacobian_is_the_finite_difference_jacobian(name, template):
    fig = builtin_figure(name)
    goals, _ = random_reachable_goals(fig, template, 5)
    pr = build_problem(fig, goals)
    assert geometric(pr)
    q = fig.random_q(np.random.default_rng(6))  # away from the goals: nonzero residuals
    _check(pr, q)


def test_prismatic_and_multi_axis_joints_and_a_posture_goal():
    fig = slider_arm()
    goals, _ = random_reachable_goals(fig, ["pose:tool", "aim:tool", "position:elbow"], 2)
    q_ref = fig.random_q(np.random.default_rng(3))
    goals.append(PostureGoal(tuple(q_ref), weight=0.3))
    pr = build_problem(fig, goals)
    assert geometric(pr)
    _check(pr, fig.random_q(np.random.default_rng(4)))


def test_a_site_on_the_world_has_a_zero_jacobian():
    fig = slider_arm()
    goals, _ = random_reachable_goals(fig, ["position:world", "pose:tool"], 2)
    pr = build_problem(fig, goals)
    _, J = residual_jacobian(pr)
    J = np.asarray(ca.Function("J", [pr.x, pr.p], [J])(fig.random_q(1), pr.p0))
    assert np.all(J[:3] == 0) and np.abs(J[3:]).max() > 1e-2


def test_ball_joints_keep_the_ad_jacobian():
    fig = humanoid(root="floating")  # a ball joint at the root
    goals, _ = random_reachable_goals(fig, ["pose:left_hand", "position:right_foot"], 8)
    pr = build_problem(fig, goals)
    assert not geometric(pr)
    _check(pr, fig.random_q(np.random.default_rng(9)))


def test_the_joint_axes_turn_the_frames_the_fk_moves():
    """Coordinate k's recorded axis and origin: turning θ_k by δ moves a carried site as a rigid
    rotation by δ about that line (checked on the FK at θ + δ e_k, not on derivatives)."""
    fig = slider_arm()
    kin = kinematics(fig)
    q = fig.random_q(np.random.default_rng(11))
    axes = ca.Function(
        "ax",
        [kin.q],
        [ca.horzcat(*[w for _, w, _ in kin.frames.coords if w is not None])]
        + [ca.horzcat(*[o for t, _, o in kin.frames.coords if t == "revolute"])],
    )
    W, origins = (np.asarray(a) for a in axes(q))
    kinds = [t for t, _, _ in kin.frames.coords]
    assert kinds == ["prismatic"] * 2 + ["revolute"] * 3 + ["prismatic", "revolute"]
    tool = fig.site_index["tool"]
    P0, R0 = kin.sites(q)
    d = 0.4
    rev = 0
    for k in range(fig.dof):
        q2 = q.copy()
        q2[k] += d
        P2, R2 = kin.sites(q2)
        w = W[:, k]
        if kinds[k] == "prismatic":
            np.testing.assert_allclose(P2[tool], P0[tool] + d * w, atol=1e-12)
            np.testing.assert_allclose(R2[tool], R0[tool], atol=1e-12)
        else:
            from scipy.spatial.transform import Rotation

            turn = Rotation.from_rotvec(d * w / np.linalg.norm(w)).as_matrix()
            o = origins[:, rev]
            rev += 1
            np.testing.assert_allclose(P2[tool], o + turn @ (P0[tool] - o), atol=1e-12)
            np.testing.assert_allclose(R2[tool], turn @ R0[tool], atol=1e-12)


@pytest.mark.parametrize(
    ("name", "template"),
    [("chain-30", ["pose:tip"]), ("panda", ["pose:panda_hand_tcp", "aim:panda_hand_tcp"])],
)
def test_the_factors_of_a_one_site_problem_multiply_to_the_finite_difference_jacobian(
    name, template
):
    fig = builtin_figure(name)
    goals, _ = random_reachable_goals(fig, template, 5)
    pr = build_problem(fig, goals)
    r_sym, T_sym, K_sym = residual_factors(pr)
    assert T_sym.shape == (pr.residual.shape[0], 6) and K_sym.shape == (6, fig.dof)
    fn = ca.Function("f", [pr.x, pr.p], [r_sym, T_sym, K_sym])
    q = fig.random_q(np.random.default_rng(6))
    r, T, K = (np.asarray(a) for a in fn(q, pr.p0))
    r_fn = ca.Function("r", [pr.x, pr.p], [pr.residual])
    np.testing.assert_allclose(r.ravel(), np.asarray(r_fn(q, pr.p0)).ravel(), atol=1e-12)
    reference = central_jacobian(lambda th: r_fn(th, pr.p0), q)
    np.testing.assert_allclose(T @ K, reference, atol=1e-6)


def test_no_factors_for_two_sites_or_a_posture_goal():
    fig = slider_arm()
    two, _ = random_reachable_goals(fig, ["pose:tool", "position:elbow"], 2)
    assert residual_factors(build_problem(fig, two)) is None
    one, q = random_reachable_goals(fig, ["pose:tool"], 2)
    assert residual_factors(build_problem(fig, one)) is not None
    posture = [*one, PostureGoal(tuple(q), weight=0.1)]
    assert residual_factors(build_problem(fig, posture)) is None
