"""The contract every registered and available back end keeps, on the same small problems.

The back ends come from the registry (``available_solvers()``), so one added later is checked
here without editing this file.  Problems (built once per module):

- ``chain-pose``: chain-7, a 9D pose goal on ``tip``;
- ``chain-position``: chain-7, a position goal on ``tip`` (for the position-only baselines);
- ``humanoid``: pose goals on both hands, positions on both feet, the eyes aimed at a point;
- ``linear``: chain-7, a pose goal on ``tip`` with two equal-coordinate rows (θ1 = θ3, θ2 = θ4).

Targets are the FK of a seeded random pose (for ``linear`` one that keeps the rows), and every
solve starts 0.25 rad (normal, clipped to the limits) from that pose: in its basin, so a local
method is expected to reach a solution; how far each gets from the rest pose is the business of
``experiments/``, not of this test.  Success is recomputed here from ``kinematics(fig).pose`` and
scipy's rotations, not taken from the result.  A back end that declares ``goal_kinds`` is run only
on problems whose goals are all of those kinds.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nlpik.errors import SolverError
from nlpik.figure.builtin import chain, humanoid
from nlpik.goals import random_reachable_goals
from nlpik.kinematics.fk import kinematics
from nlpik.problem import Problem, build_problem
from nlpik.problem.linear import LinearConstraints
from nlpik.solvers import Status, available_solvers, get_solver, solve

NAMES = [d["name"] for d in available_solvers() if d["available"]]

#: Back ends that must solve each problem from the perturbed start (measured; others must keep
#: the contract and, where unconstrained, not return a worse point than the start).
GRADIENT_NLP = {
    "ipopt",
    "ipopt-lbfgs",
    "sqpmethod",
    "sqp-gauss-newton",
    "sqp-lbfgs",
    "sqp-trust-region",
    "fatrop",
    "nlopt-slsqp",
    "nlopt-mma",
    "nlopt-ccsaq",
    "nlopt-lbfgs",
    "nlopt-tnewton",
    "nlopt-var2",
    "nlopt-auglag",
}
MUST_SUCCEED = {
    "chain-pose": GRADIENT_NLP | {"nlopt-mlsl", "nlopt-bobyqa"},
    "chain-position": GRADIENT_NLP | {"nlopt-mlsl", "nlopt-bobyqa"},
    "humanoid": GRADIENT_NLP,
    "linear": {
        "ipopt",
        "ipopt-lbfgs",
        "sqpmethod",
        "sqp-gauss-newton",
        "sqp-lbfgs",
        "sqp-trust-region",
        "fatrop",
        "nlopt-slsqp",
        "nlopt-auglag",
    },
}
#: Settings for this test (everything else at the back end's defaults).
SETTINGS = {
    # conservative steps: about 350–1100 improving evaluations here
    "nlopt-mma": {"max_iter": 3000},
    "nlopt-ccsaq": {"max_iter": 3000},
    "nlopt-mlsl": {"time_limit": 2.0},  # stops at stopval, maxeval or maxtime only
    # derivative-free: a modest budget (COBYLA's own linear algebra on the humanoid costs
    # ~0.6 ms/eval)
    "nlopt-bobyqa": {"maxeval": 1500},
    "nlopt-cobyla": {"maxeval": 1500},
    "nlopt-sbplx": {"maxeval": 1500},
}
#: Iterations a warm start from a solution may take, by back end (default: WARM_DEFAULT).
WARM_ITERS = {
    "ipopt": 5,
    "fatrop": 5,
    # quasi-Newton IPOPT cannot certify tol = 1e-10 from a solution: it stays there up to max_iter
    "ipopt-lbfgs": 200,
    # conservative approximations: every tiny improving inner step counts (37 measured for CCSAQ)
    "nlopt-mma": 60,
    "nlopt-ccsaq": 60,
}
WARM_DEFAULT = 10
#: Back ends whose own settings make warm starts cheap.
WARM_SETTINGS = {
    "ipopt": {"warm_start": True},
    "ipopt-lbfgs": {"warm_start": True},
    "fatrop": {"warm_start": True},
}


@dataclass
class Case:
    name: str
    problem: Problem
    q_true: np.ndarray
    q0: np.ndarray


def _start(problem: Problem, q_true: np.ndarray, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.clip(q_true + rng.normal(0.0, 0.25, q_true.size), problem.lbx, problem.ubx)


@functools.cache
def case(name: str) -> Case:
    if name in ("chain-pose", "chain-position"):
        fig = chain(7)
        kind = "pose" if name == "chain-pose" else "position"
        goals, q = random_reachable_goals(fig, [f"{kind}:tip"], 11)
        problem = build_problem(fig, goals)
    elif name == "humanoid":
        fig = humanoid()
        goals, q = random_reachable_goals(
            fig,
            [
                "pose:left_hand",
                "pose:right_hand",
                "position:left_foot",
                "position:right_foot",
                "aim:eyes",
            ],
            12,
        )
        problem = build_problem(fig, goals)
    elif name == "linear":
        fig = chain(7)
        rng = np.random.default_rng(13)
        q = fig.random_q(rng)
        q[3], q[4] = q[1], q[2]
        goals, q = random_reachable_goals(fig, ["pose:tip"], rng, q=q)
        lin = LinearConstraints.equal_coordinates(fig, [["j1", "j3"], ["j2", "j4"]])
        problem = build_problem(fig, goals, linear=lin)
    else:
        raise KeyError(name)
    return Case(name, problem, q, _start(problem, q, 7))


def runs_on(name: str, c: Case) -> bool:
    """Whether back end ``name`` is meant to take problem ``c`` (goal kinds, constraints)."""
    cls = get_solver(name)
    kinds = cls.takes.goal_kinds
    if kinds is not None and any(g.kind not in kinds for g in c.problem.goals):
        return False
    if c.problem.has_constraints:
        return cls.takes.rows in ("all", "linear")
    return True


def settings_for(name: str, **more) -> dict:
    return {**SETTINGS.get(name, {}), **more}


@functools.cache
def cold(name: str, case_name: str):
    c = case(case_name)
    return solve(c.problem, name, settings_for(name), q0=c.q0)


def pairs(case_names):
    out = []
    for cn in case_names:
        for n in NAMES:
            out.append(pytest.param(n, cn, id=f"{n}-{cn}"))
    return out


ALL_CASES = ("chain-pose", "chain-position", "humanoid", "linear")


def need(name: str, case_name: str) -> Case:
    c = case(case_name)
    if not runs_on(name, c):
        pytest.skip(f"{name} does not take {case_name} (goal kinds or constraints)")
    return c


# ---- independent judgement -------------------------------------------------------------------


def independent_errors(c: Case, q: np.ndarray) -> list[tuple[float, float]]:
    """(error, tolerance) of every goal measure at q, from kinematics().pose and scipy rotations."""
    kin = kinematics(c.problem.figure)
    tol = c.problem.tolerances
    out = []
    for goal in c.problem.goals:
        T = kin.pose(q, goal.site)
        R, p = T[:3, :3], T[:3, 3]
        if goal.kind in ("position", "pose"):
            out.append((float(np.linalg.norm(np.asarray(goal.target) - p)), tol["position"]))
        if goal.kind == "pose":
            x, y = np.asarray(goal.x_axis), np.asarray(goal.y_axis)
            Rg = np.column_stack([x, y, np.cross(x, y)])
            out.append((float(Rotation.from_matrix(Rg.T @ R).magnitude()), tol["orientation"]))
        if goal.kind == "aim":
            a, d = R @ np.asarray(goal.axis), np.asarray(goal.target) - p
            cosang = np.clip(a @ d / (np.linalg.norm(a) * np.linalg.norm(d)), -1.0, 1.0)
            out.append((float(np.arccos(cosang)), tol["aim"]))
    return out


def linear_violation(c: Case, q: np.ndarray) -> float:
    lin = c.problem.linear
    if lin is None:
        return 0.0
    Aq = lin.A @ q
    return float(max(0.0, np.max(lin.lb - Aq), np.max(Aq - lin.ub)))


def limit_violation(c: Case, q: np.ndarray) -> float:
    fig = c.problem.figure
    return float(max(0.0, np.max(fig.lower - q), np.max(q - fig.upper)))


def independent_success(c: Case, q: np.ndarray) -> tuple[bool, bool]:
    """(success, clear-cut): clear-cut is False when an error sits within 0.1% of its tolerance."""
    errs = independent_errors(c, q)
    ok = (
        all(e <= t for e, t in errs)
        and limit_violation(c, q) <= 1e-6
        and linear_violation(c, q) <= 1e-6
    )
    clear = all(abs(e - t) > 1e-3 * t for e, t in errs)
    return ok, clear


# ---- the problems themselves -------------------------------------------------------------------


@pytest.mark.parametrize("case_name", ALL_CASES)
def test_generating_pose_is_a_solution_and_the_start_is_not(case_name):
    c = case(case_name)
    assert independent_success(c, c.q_true)[0]
    assert not independent_success(c, c.q0)[0]
    assert linear_violation(c, c.q_true) <= 1e-12


# ---- every back end on every problem it takes ------------------------------------------------


@pytest.mark.parametrize(("name", "case_name"), pairs(ALL_CASES))
def test_joints_within_limits_and_linear_rows(name, case_name):
    c = need(name, case_name)
    r = cold(name, case_name)
    assert r.q.shape == (c.problem.dof,) and np.all(np.isfinite(r.q))
    assert limit_violation(c, r.q) <= 1e-9, (
        f"{name} left the joint limits by {limit_violation(c, r.q):.2e}"
    )
    if name in MUST_SUCCEED[case_name] or r.success:
        assert linear_violation(c, r.q) <= 1e-6


@pytest.mark.parametrize(("name", "case_name"), pairs(ALL_CASES))
def test_success_agrees_with_independent_fk(name, case_name):
    c = need(name, case_name)
    r = cold(name, case_name)
    ok, clear = independent_success(c, r.q)
    if clear:
        assert r.success == ok, (
            f"{name}: result says success={r.success}, FK says {ok}: {r.goal_errors}"
        )
    assert (r.status == Status.SUCCESS) == r.success


@pytest.mark.parametrize(("name", "case_name"), pairs(ALL_CASES))
def test_expected_outcome(name, case_name):
    c = need(name, case_name)
    r = cold(name, case_name)
    if name in MUST_SUCCEED[case_name]:
        assert r.success, f"{name} on {case_name}: {r.status.value} {r.raw_status} {r.goal_errors}"
    if not c.problem.has_constraints:
        f0 = float(c.problem.f_fn(c.q0, c.problem.p0))
        assert r.objective <= f0 + 1e-12, (
            f"{name} returned f={r.objective:.3e} above the start's {f0:.3e}"
        )
        if name in MUST_SUCCEED[case_name] or get_solver(name).family == "nlopt":
            # derivative-free included: a modest budget halves f at least
            assert r.objective < 0.5 * f0


@pytest.mark.parametrize(("name", "case_name"), pairs(ALL_CASES))
def test_history_is_nonempty_with_monotone_time_and_counts(name, case_name):
    need(name, case_name)
    r = cold(name, case_name)
    h = r.history
    assert len(h) >= 1
    assert h.elapsed.shape == h.objective.shape == (len(h),)
    assert np.all(np.diff(h.elapsed) >= 0.0)
    assert 0.0 <= h.elapsed[0] and h.elapsed[-1] <= r.solve_time + 1e-3
    assert r.n_f >= 1 and r.n_grad >= 0  # something evaluated the objective


@pytest.mark.parametrize(("name", "case_name"), pairs(("chain-pose", "humanoid")))
def test_warm_start_from_a_solution_converges_at_once(name, case_name):
    c = need(name, case_name)
    cls = get_solver(name)
    if getattr(cls, "kind", None) in ("derivative-free", "global") and case_name != "chain-pose":
        pytest.skip("derivative-free and global back ends are held to the small chain")
    r = cold(name, case_name)
    q_sol = r.q if r.success else c.q_true
    assert independent_success(c, q_sol)[0]
    w = solve(c.problem, name, settings_for(name, **WARM_SETTINGS.get(name, {})), q0=q_sol)
    assert w.success, f"{name} warm: {w.status.value} {w.raw_status} {w.goal_errors}"
    bound = WARM_ITERS.get(name, WARM_DEFAULT)
    if getattr(cls, "kind", None) in ("derivative-free", "global"):
        bound = settings_for(name).get("max_iter", 200)  # every improving trial point counts
    assert w.iterations <= bound, f"{name} took {w.iterations} iterations from a solution"


# ---- errors, caps, settings ----------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_a_raising_back_end_returns_error_unless_strict(name, monkeypatch):
    cls = get_solver(name)
    c = case("chain-position") if cls.takes.goal_kinds else case("chain-pose")
    message = f"boom from {name}"

    def explode(self, *args, **kwargs):
        raise RuntimeError(message)

    monkeypatch.setattr(cls, "run", explode)
    r = solve(c.problem, name, q0=c.q0)
    assert r.status == Status.ERROR and not r.success
    assert message in r.message
    with pytest.raises(RuntimeError, match=message):
        solve(c.problem, name, {"strict": True}, q0=c.q0)


@pytest.mark.parametrize("name", NAMES)
def test_iteration_cap_is_honoured(name):
    cls = get_solver(name)
    c = case("chain-position") if cls.takes.goal_kinds else case("humanoid")
    case_name = "chain-position" if cls.takes.goal_kinds else "humanoid"
    r = solve(c.problem, name, settings_for(name, max_iter=2), q0=c.q0)
    # fatrop counts the start as an iteration: allow one more than the cap
    assert r.iterations <= 3, f"{name} ran {r.iterations} iterations with max_iter=2"
    assert r.status in (Status.SUCCESS, Status.MAX_ITER, Status.LOCAL_MINIMUM), (
        r.status,
        r.message,
    )
    full = cold(name, case_name)
    if full.iterations > 3:  # the capped run is cut short, not stalled
        assert r.status == Status.MAX_ITER or r.success, (r.status, r.raw_status)
    if not full.success:
        assert not r.success


@pytest.mark.parametrize("name", NAMES)
def test_unknown_setting_raises_with_the_valid_keys(name):
    c = case("chain-pose")
    with pytest.raises(SolverError) as info:
        solve(c.problem, name, {"no_such_setting": 1}, q0=c.q0)
    text = str(info.value)
    assert "no_such_setting" in text
    for key in ("max_iter", "time_limit", *get_solver(name).settings):
        assert repr(key) in text


@pytest.mark.parametrize("name", NAMES)
def test_constraints_refused_by_back_ends_that_do_not_take_them(name):
    cls = get_solver(name)
    c = case("linear")
    if runs_on(name, c) or cls.takes.goal_kinds:
        pytest.skip(f"{name} takes linear rows (or not pose goals at all)")
    r = solve(c.problem, name, q0=c.q0)
    assert r.status == Status.REFUSED and not r.success  # a refusal, not a failure of the back end
    assert "constraint" in r.message and np.isnan(r.solve_time)  # nothing ran
    with pytest.raises(SolverError):
        solve(c.problem, name, {"strict": True}, q0=c.q0)
