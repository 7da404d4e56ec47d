"""The classical baselines (jacobian-transpose, dls, dls-fixed, ccd, fabrik) and the restarts
wrapper, checked against closed-form planar kinematics written here, brute-force 1-D optima and
finite displacements of the one FK."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nlpik.errors import SolverError
from nlpik.figure.builtin import builtin_figure, chain, humanoid
from nlpik.goals import PositionGoal, random_reachable_goals
from nlpik.kinematics.fk import kinematics
from nlpik.problem.builder import build_problem
from nlpik.problem.linear import LinearConstraints
from nlpik.solvers import solve
from nlpik.solvers.turns import best_turn, clamp_turn

POSITION_SOLVERS = ["jacobian-transpose", "dls", "dls-fixed", "ccd", "fabrik"]


def rotate(points: np.ndarray, origin: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Points (3, K) turned by ``angle`` about the line through ``origin`` along unit ``axis``
    (scipy)."""
    R = Rotation.from_rotvec(np.asarray(axis) * angle).as_matrix()
    return origin[:, None] + R @ (points - origin[:, None])


def turn(vectors: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Directions (3, K) turned by ``angle`` about unit ``axis`` (scipy)."""
    return Rotation.from_rotvec(np.asarray(axis) * angle).as_matrix() @ vectors


def planar_tip(q: np.ndarray, step: float) -> np.ndarray:
    """Tip of a planar chain of z hinges with equal links: Σ step·(cos, sin)(cumulative angle)."""
    a = np.cumsum(q)
    return np.array([step * np.cos(a).sum(), step * np.sin(a).sum(), 0.0])


# ---- closed-form pieces ------------------------------------------------------------------------


def test_best_turn_is_the_brute_force_optimum():
    rng = np.random.default_rng(4)
    for _ in range(20):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        a, b, w = rng.normal(size=(3, 3)), rng.normal(size=(3, 3)), rng.uniform(0.1, 2.0, 3)
        o = np.zeros(3)
        grid = np.linspace(-math.pi, math.pi, 20001)
        # Rodrigues on the whole grid at once: R(g)a = cos g a + sin g (n × a) + (1 − cos g)(n·a) n
        c, s_ = np.cos(grid)[:, None, None], np.sin(grid)[:, None, None]
        Ra = c * a + s_ * np.cross(n, a, axis=0) + (1 - c) * np.outer(n, n @ a)
        cost = np.sum(w * np.sum((Ra - b) ** 2, axis=1), axis=1)
        phi = best_turn(a, b, w, n)
        assert abs(math.remainder(phi - grid[int(np.argmin(cost))], 2 * math.pi)) < 1e-3
        assert np.dot(w, np.sum((rotate(a, o, n, phi) - b) ** 2, axis=0)) <= cost.min() + 1e-12


def test_best_turn_leaves_a_joint_whose_arms_lie_on_its_axis():
    n = np.array([0.0, 0.6, 0.8])
    a = np.outer(n, [1.0, 2.0]) + 1e-17  # on the axis up to round-off: every turn is as good
    b = np.outer(n, [3.0, -1.0])
    assert best_turn(a, b, np.ones(2), n) == 0.0
    off = a + np.array([[0.1], [0.0], [0.0]])  # off the axis: a definite optimum
    assert best_turn(off, b + np.array([[0.0], [0.1], [0.0]]), np.ones(2), n) != 0.0


@pytest.mark.parametrize(
    "phi,lo,hi",
    [
        (0.5, -1, 1),
        (2.0, -1, 1),
        (-2.5, -1, 1),
        (3.0, -1, 1),
        (-0.1, 0.2, 0.9),
        (6.0, -1, 1),
        (1.0, -10, 10),
    ],
)
def test_clamp_turn_maximises_cos_on_the_interval(phi, lo, hi):
    grid = np.linspace(lo, hi, 200001)
    best = grid[np.argmax(np.cos(grid - phi))]
    got = clamp_turn(phi, lo, hi)
    assert lo <= got <= hi
    assert math.cos(got - phi) >= math.cos(best - phi) - 1e-9


@pytest.mark.parametrize("name", ["chain-7", "octopus-2x4"])
def test_joint_axes_match_finite_displacements_of_the_fk(name):
    _check_axes(builtin_figure(name))


def test_joint_axes_of_a_floating_humanoid_with_prismatic_root_and_ball_joint():
    fig = humanoid(root="floating")
    assert kinematics(fig).joint_axes().ball.sum() == 3
    _check_axes(fig)


def _check_axes(fig):
    kin = kinematics(fig)
    ja = kin.joint_axes()
    q = fig.random_q(0)
    PL, origins, W, PS = ja(q)
    P_ref, _ = kin.sites(q)
    np.testing.assert_allclose(PS.T, P_ref, atol=1e-12)
    d = 0.3
    for k in range(fig.dof):
        q2 = q.copy()
        ja.turn(q2, k, d)  # q2[k] += d, or for a ball joint the rotation vector of the turn
        if not ja.ball[k]:
            others = np.arange(fig.dof) != k
            assert np.array_equal(q2[others], q[others]) and q2[k] == q[k] + d
        P2, _ = kin.sites(q2)  # the one FK, evaluated independently of JointAxes
        L2, _ = kin.links(q2)
        _, _, W2, _ = ja(q2)
        moved = ja.moves_sites[k]
        if ja.revolute[k]:
            exp_s = rotate(PS[:, moved], origins[:, k], W[:, k], d)
            exp_l = rotate(PL[:, ja.moves_links[k]], origins[:, k], W[:, k], d)
            np.testing.assert_allclose(
                turn(W[:, ja.axes_after[k]], W[:, k], d), W2[:, ja.axes_after[k]], atol=1e-12
            )
        else:
            exp_s = PS[:, moved] + d * W[:, [k]]
            exp_l = PL[:, ja.moves_links[k]] + d * W[:, [k]]
        np.testing.assert_allclose(exp_s, P2[moved].T, atol=1e-12)
        np.testing.assert_allclose(exp_l, L2[ja.moves_links[k]].T, atol=1e-12)
        still = np.setdiff1d(np.arange(len(fig.sites)), moved)
        np.testing.assert_allclose(PS[:, still], P2[still].T, atol=1e-12)


# ---- planar chains with closed-form targets ----------------------------------------------------


@pytest.mark.parametrize("solver", POSITION_SOLVERS)
def test_planar_two_link_reaches_the_closed_form_solution(solver):
    fig = chain(2, length=1.0, axes="z")  # links of 0.5 m
    target = np.array([0.55, 0.45, 0.0])
    # the back ends stop on the tolerance asked for: 1e-5, within the 1e-4 checked below
    pr = build_problem(fig, [PositionGoal("tip", tuple(target))], tolerances={"position": 1e-5})
    r = solve(pr, solver, {"max_iter": 500})
    assert r.success, (solver, r.message)
    np.testing.assert_allclose(planar_tip(r.q, 0.5), target, atol=1e-4)
    # law of cosines: the elbow angle is ±acos((r² − l₁² − l₂²) / (2 l₁ l₂))
    elbow = math.acos((target @ target - 0.5) / 0.5)
    assert abs(abs(r.q[1]) - elbow) < 1e-3


@pytest.mark.parametrize("solver", POSITION_SOLVERS)
def test_planar_five_link_reaches_targets_of_known_angles(solver):
    fig = chain(5, length=1.0, axes="z")
    for q_true in ([0.3, -0.4, 0.8, 0.2, -0.5], [1.2, 0.6, -0.9, 0.4, 0.7]):
        target = planar_tip(np.array(q_true), 0.2)
        pr = build_problem(fig, [PositionGoal("tip", tuple(target))], tolerances={"position": 1e-5})
        r = solve(pr, solver, {"max_iter": 500})
        assert r.success, (solver, q_true, r.message)
        assert np.linalg.norm(planar_tip(r.q, 0.2) - target) < 1e-4


@pytest.mark.parametrize("solver", POSITION_SOLVERS)
def test_limits_hold_at_every_iterate(solver):
    fig = chain(4, length=1.0, axes="z", limit=0.3)
    reachable = planar_tip(np.array([0.3, 0.3, 0.1, -0.2]), 0.25)  # two joints on their limits
    behind = np.array([-0.5, 0.2, 0.0])  # not reachable with |θ| ≤ 0.3
    for target, ok in ((reachable, True), (behind, False)):
        pr = build_problem(fig, [PositionGoal("tip", tuple(target))])
        r = solve(pr, solver, {"max_iter": 300})
        assert r.success == ok, (solver, target, r.message)
        assert np.all(np.abs(r.q) <= 0.3)
        assert np.nanmax(r.history.violation) == 0.0


def test_jacobian_transpose_and_dls_accept_every_goal_kind():
    fig = builtin_figure("chain-7")
    goals, _ = random_reachable_goals(fig, ["pose:tip"], 2)
    pr = build_problem(fig, goals)
    for solver in ("dls", "dls-fixed", "jacobian-transpose"):
        r = solve(pr, solver, {"max_iter": 500})
        assert r.objective < pr.f_fn(fig.rest, pr.p0)
    assert solve(pr, "dls").success


# ---- trees with several goals ------------------------------------------------------------------


@pytest.mark.parametrize("solver", ["ccd", "fabrik", "dls"])
@pytest.mark.parametrize(
    "figure,sites",
    [("octopus-2x4", ["arm0_tip", "arm1_tip"]), ("humanoid", ["left_hand", "right_hand"])],
)
def test_multi_goal_trees(solver, figure, sites):
    fig = builtin_figure(figure)
    for seed in (0, 1):
        goals, _ = random_reachable_goals(fig, [f"position:{s}" for s in sites], seed)
        pr = build_problem(fig, goals)
        r = solve(pr, solver, {"max_iter": 500})
        assert r.success, (solver, figure, seed, r.message)
        assert r.max_error("position") < 1e-3
        assert np.nanmax(r.history.violation) == 0.0


def test_ccd_and_fabrik_refuse_other_goal_kinds_and_name_alternatives():
    fig = builtin_figure("chain-7")
    goals, _ = random_reachable_goals(fig, ["pose:tip"], 0)
    pr = build_problem(fig, goals)
    for solver in ("ccd", "fabrik"):
        with pytest.raises(SolverError, match="'position'.*'dls'"):
            solve(pr, solver, {"strict": True})


def test_baselines_refuse_linear_rows_and_name_zhao_badler():
    fig = chain(3)
    lin = LinearConstraints(np.array([[1.0, -1.0, 0.0]]), [0.0], [0.0])
    pr = build_problem(fig, [PositionGoal("tip", (0.5, 0.5, 0.0))], linear=lin)
    for solver in POSITION_SOLVERS:
        with pytest.raises(SolverError, match="linear constraint.*'zhao-badler'"):
            solve(pr, solver, {"strict": True})


@pytest.mark.parametrize("solver", POSITION_SOLVERS)
def test_iteration_cap_time_limit_and_warm_start(solver):
    fig = builtin_figure("humanoid")
    goals, q_true = random_reachable_goals(fig, ["position:left_hand", "position:right_hand"], 3)
    pr = build_problem(fig, goals)
    r = solve(pr, solver, {"max_iter": 2})
    assert r.iterations <= 2 and len(r.history) <= 3
    r = solve(
        pr,
        solver,
        {"max_iter": 10**7, "time_limit": 0.02, "tol": 0.0, "ftol": 0.0}
        if solver in ("ccd", "fabrik")
        else {"max_iter": 10**7, "time_limit": 0.02, "tol": 0.0},
    )
    assert r.solve_time < 0.5
    warm = solve(pr, solver, q0=q_true)  # the pose the targets came from
    assert warm.success and warm.iterations == 0


# ---- restarts ----------------------------------------------------------------------------------


def test_restarts_succeed_where_one_dls_run_fails():
    fig = builtin_figure("humanoid")
    sites = ["left_hand", "right_hand", "left_foot", "right_foot"]
    goals, _ = random_reachable_goals(fig, [f"position:{s}" for s in sites], 1)
    pr = build_problem(fig, goals)
    single = solve(pr, "dls")
    assert not single.success  # from the rest pose (straight knees on their limits) DLS is stuck
    r = solve(pr, "restarts", {"inner": "dls", "budget": 5.0, "seed": 0})
    assert r.success, r.message
    restarts = int(np.nanmax(r.history.extra["restart"]))
    assert restarts >= 1 and f"({restarts} restarts)" in r.message
    assert r.history.extra["restart"][0] == 0.0
    again = solve(pr, "restarts", {"inner": "dls", "budget": 5.0, "seed": 0})
    np.testing.assert_array_equal(again.q, r.q)  # seeded: reproducible


def test_restarts_keep_the_best_when_the_budget_runs_out():
    fig = chain(4, length=1.0, axes="z", limit=0.3)
    # unreachable within the limits
    pr = build_problem(fig, [PositionGoal("tip", (-0.5, 0.2, 0.0))])
    never = {"local_repeats": 0, "patience": 0}  # no local-minimum stop: the budget ends it
    r = solve(pr, "restarts", {"inner": "ccd", "budget": 0.2, "max_restarts": 10**6, **never})
    assert not r.success and r.status.value == "time_limit"
    assert r.solve_time < 1.0
    best = min(r.history.objective)
    assert r.objective <= best + 1e-12


def test_restarts_refuse_itself_and_unknown_inner():
    pr = build_problem(chain(2), [PositionGoal("tip", (0.5, 0.2, 0.0))])
    with pytest.raises(SolverError, match="not 'restarts'"):
        solve(pr, "restarts", {"inner": "restarts", "strict": True})
    with pytest.raises(SolverError, match="unknown solver 'nope'.*'dls'"):
        solve(pr, "restarts", {"inner": "nope", "strict": True})


def test_restarts_take_what_their_inner_back_end_takes():
    fig = chain(3)
    lin = LinearConstraints(np.array([[1.0, -1.0, 0.0]]), [0.0], [0.0])
    target = kinematics(fig).pose(np.array([0.3, 0.3, -0.4]), "tip")[:3, 3]  # keeps θ0 = θ1
    pr = build_problem(fig, [PositionGoal("tip", tuple(target))], linear=lin)
    with pytest.raises(
        SolverError, match=r"'restarts' \(inner 'dls'\).*linear constraint.*'zhao-badler'"
    ):
        solve(pr, "restarts", {"inner": "dls", "strict": True})
    r = solve(pr, "restarts", {"inner": "zhao-badler", "budget": 5.0})
    assert r.success and abs(r.q[0] - r.q[1]) <= 1e-9
