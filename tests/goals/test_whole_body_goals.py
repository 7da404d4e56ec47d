"""The whole-body goal kinds — centre of mass, support, collision, relative — on real solves,
their residuals' Jacobians against finite differences, and the bad input they refuse.

Recomputed geometry is independent where it matters: penetration by coal, the support polygon by
scipy's convex hull, relative frames by scipy's rotations."""

from __future__ import annotations

import numpy as np
import pytest
from finite_differences import central_jacobian
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from nlpik.collision.obstacles import Obstacle, obstacle_from_inline
from nlpik.errors import FigureError, GoalError
from nlpik.figure import humanoid
from nlpik.goals import (
    CenterOfMassGoal,
    CollisionGoal,
    OrientationGoal,
    PoseGoal,
    PositionGoal,
    RelativeGoal,
    SupportGoal,
    parse_goal,
)
from nlpik.kinematics.fk import kinematics
from nlpik.problem import build_problem
from nlpik.solvers import solve
from nlpik.spatial.quaternion import quat_from_matrix

coal = pytest.importorskip("coal")
FEET = ("left_heel", "left_toe_tip", "right_heel", "right_toe_tip")
#: A few pairs a reaching hand meets: quick to build, and enough to block the straight path.
HAND_PAIRS = tuple(
    ("right_hand", other) for other in ("chest", "abdomen", "pelvis", "left_thigh", "left_forearm")
) + (("right_forearm", "chest"), ("right_forearm", "abdomen"))


@pytest.fixture(scope="module")
def floating():
    return humanoid(floating_base=True)


def planted(fig):
    kin = kinematics(fig)
    out = []
    for s in ("left_foot", "right_foot"):
        T = kin.pose(fig.rest, s)
        out.append(PoseGoal.from_quat(s, tuple(T[:3, 3]), tuple(quat_from_matrix(T[:3, :3]))))
    return out


def world_capsules(fig, q):
    P, R = kinematics(fig).links(q)
    out = {}
    for s in fig.shapes:
        i = fig.joint_index[s.parent]
        out[s.name] = (P[i] + R[i] @ s.a, P[i] + R[i] @ s.b, s.radius)
    return out


def coal_distance(c1, c2):
    def shape(a, b, r):
        L = np.linalg.norm(b - a)
        z = (b - a) / L
        Rm, _ = Rotation.align_vectors([z], [[0, 0, 1]])
        return coal.Capsule(r, L), coal.Transform3s(Rm.as_matrix(), (a + b) / 2)

    req = coal.DistanceRequest()
    req.gjk_tolerance = 1e-14
    return coal.distance(*shape(*c1), *shape(*c2), req, coal.DistanceResult())


def hull_margin(fig, q, sites):
    """How far inside the support polygon the CM's ground projection is (scipy's hull)."""
    kin = kinematics(fig)
    pts = np.array([kin.pose(q, s)[:2, 3] for s in sites])
    c = kin.com(q)[:2]
    hull = ConvexHull(pts)
    return -max(np.dot(eq[:2], c) + eq[2] for eq in hull.equations)


def test_reaching_far_in_front_keeps_balance_and_clear_of_the_body(floating):
    fig = floating
    reach = PositionGoal("right_hand", (0.75, -0.15, 0.9))
    support = SupportGoal(FEET, 0.02)
    coll = CollisionGoal(0.0, pairs=HAND_PAIRS)
    prob = build_problem(fig, [reach], [*planted(fig), support, coll])
    r = solve(prob, "ipopt")
    assert r.success, r.status
    assert hull_margin(fig, r.q, FEET) >= 0.02 - 1e-6
    caps = world_capsules(fig, r.q)
    for a, b in HAND_PAIRS:
        assert coal_distance(caps[a], caps[b]) >= -1e-6
    # without the support the same reach tips the centre of mass out over the toes
    free = solve(build_problem(fig, [reach], planted(fig)), "ipopt")
    assert hull_margin(fig, free.q, FEET) < 0.0


def test_a_target_inside_the_chest_is_missed_without_penetrating_it():
    fig = humanoid()
    # the chest capsule's axis, in the chest site's frame: the target moves with the chest
    inside = RelativeGoal("chest", PositionGoal("right_hand", (-0.08, 0.0, -0.02)))
    prob = build_problem(fig, [inside], [CollisionGoal(0.01, pairs=HAND_PAIRS)])
    r = solve(prob, "ipopt")
    caps = world_capsules(fig, r.q)
    assert min(coal_distance(caps[a], caps[b]) for a, b in HAND_PAIRS) >= 0.01 - 1e-6
    assert r.goal_errors[0]["position"] > 0.1  # the hand stops at the surface
    assert prob.goal_errors(r.q)[1]["penetration"] <= 1e-6
    free = solve(build_problem(fig, [inside]), "ipopt")
    assert free.goal_errors[0]["position"] < 1e-3  # without the constraint it goes through


def test_centre_of_mass_goal_moves_the_hips_and_auto_takes_the_soft_one(floating):
    fig = floating
    c0 = kinematics(fig).com(fig.rest)
    target = (c0[0] + 0.06, c0[1] - 0.04, 0.0)
    prob = build_problem(fig, [CenterOfMassGoal(target[:2], horizontal=True)], planted(fig))
    r = solve(prob, "ipopt")
    assert r.success
    np.testing.assert_allclose(kinematics(fig).com(r.q)[:2], target[:2], atol=1e-3)
    soft = build_problem(fig, [CenterOfMassGoal(tuple(c0 + [0.0, 0.0, -0.05])), *planted(fig)])
    auto = solve(soft)  # soft goals only: the compiled fast path
    assert auto.success
    assert np.linalg.norm(kinematics(fig).com(auto.q) - (c0 + [0, 0, -0.05])) <= 1e-3


def test_relative_goals_hold_one_hand_in_the_frame_of_the_other():
    fig = humanoid()
    offset = (0.0, 0.35, 0.0)
    turn = Rotation.from_euler("z", 180, degrees=True).as_matrix()
    goals = [
        RelativeGoal("right_hand", PositionGoal("left_hand", offset)),
        RelativeGoal(
            "right_hand", OrientationGoal("left_hand", tuple(turn[:, 0]), tuple(turn[:, 1]))
        ),
        PositionGoal("right_hand", (0.4, -0.1, 1.2)),
    ]
    prob = build_problem(fig, goals)
    r = solve(prob, "ipopt")
    assert r.success
    kin = kinematics(fig)
    Tr, Tl = kin.pose(r.q, "right_hand"), kin.pose(r.q, "left_hand")
    rel = np.linalg.inv(Tr) @ Tl
    np.testing.assert_allclose(rel[:3, 3], offset, atol=1e-3)
    angle = Rotation.from_matrix(rel[:3, :3].T @ turn).magnitude()
    assert angle < 1e-2


@pytest.mark.parametrize(
    "goals",
    [
        [CenterOfMassGoal((0.05, 0.02, 0.95))],
        [SupportGoal(FEET, 0.05)],
        [CollisionGoal(0.05, (Obstacle("sphere", (0.3, -0.2, 1.0, 0.1)),), pairs=HAND_PAIRS)],
        [RelativeGoal("right_hand", PoseGoal.from_quat("left_hand", (0, 0.3, 0), (1, 0, 0, 0)))],
    ],
    ids=["com", "support", "collision", "relative"],
)
def test_residual_jacobians_equal_finite_differences(floating, goals):
    prob = build_problem(floating, goals)
    rng = np.random.default_rng(4)
    for q in floating.random_q(rng, n=4, unbounded_range=0.5) * 0.4:
        r, J = prob.residual_fn(q, prob.p0)
        fd = central_jacobian(lambda x: np.asarray(prob.residual_fn(x, prob.p0)[0]).ravel(), q)
        np.testing.assert_allclose(np.asarray(J), fd, atol=2e-6)


def test_inline_forms():
    assert parse_goal("com:0.1,0,0.9")[0] == CenterOfMassGoal((0.1, 0.0, 0.9))
    assert parse_goal("com:0.1,0")[0] == CenterOfMassGoal((0.1, 0.0), horizontal=True)
    goal, hard = parse_goal("support:left_foot,right_foot:0.03!")
    assert goal == SupportGoal(("left_foot", "right_foot"), 0.03) and hard
    assert parse_goal("collision:0.01@10")[0] == CollisionGoal(0.01, weight=10.0)
    goal, _ = parse_goal("relative:right_hand:position:left_hand:0,0.3,0")
    assert goal == RelativeGoal("right_hand", PositionGoal("left_hand", (0.0, 0.3, 0.0)))
    assert obstacle_from_inline("box:0.5,0,1:0.1,0.2,0.3") == Obstacle(
        "box", (0.5, 0, 1, 0.1, 0.2, 0.3, 1, 0, 0, 0)
    )


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (
            lambda: RelativeGoal("left_hand", PositionGoal("left_hand", (0, 0, 0))),
            "same site 'left_hand'",
        ),
        (lambda: SupportGoal(()), "at least one contact site"),
        (lambda: obstacle_from_inline("sphere:0,0,1:-0.1"), r"radius must be >= 0 \[m\]; got -0.1"),
        (lambda: obstacle_from_inline("capsule:0,0,0:0,0,1:-0.2"), "radius must be >= 0"),
        (lambda: parse_goal("support:"), "expected the form support:SITE"),
        (lambda: CollisionGoal(0.0, self_collision=False), "needs obstacles"),
    ],
)
def test_bad_input_is_refused_in_one_line(make, match):
    with pytest.raises(GoalError, match=match) as err:
        make()
    assert "\n" not in str(err.value)


def test_centre_of_mass_goals_name_the_links_without_mass():
    import sysconfig
    from pathlib import Path

    from nlpik.figure.urdf import load_urdf

    path = Path(sysconfig.get_paths()["purelib"]) / (
        "cmeel.prefix/share/example-robot-data/robots/human_description/robots/human.urdf"
    )
    fig = load_urdf(path)
    with pytest.raises(GoalError, match="left_upperleg_virtual, left_upperleg_virtual_2"):
        build_problem(fig, [CenterOfMassGoal((0, 0, 1))])
    build_problem(load_urdf(path, massless=True), [CenterOfMassGoal((0, 0, 1))])
    with pytest.raises(GoalError, match="no mass model"):
        build_problem(
            load_urdf(Path(__file__).parents[2] / "src/nlpik/data/panda.urdf", massless=True),
            [CenterOfMassGoal((0, 0, 1))],
        )


def test_a_figure_without_capsules_is_refused_for_collision():
    from nlpik.figure import panda

    with pytest.raises(GoalError, match="has no collision capsules"):
        build_problem(panda(), [CollisionGoal(0.0)])
    with pytest.raises(FigureError, match="radius must be finite and >= 0"):
        from nlpik.figure.shapes import Capsule

        Capsule("c", None, (0, 0, 0), (0, 0, 1), -0.01)
