"""The compiled fast path against independent answers.

- planar two-link arms: closed-form inverse kinematics (law of cosines) and FK written here;
- a target out of reach of the limits: the answer on the bound from geometry, and the KKT signs
  of a finite-difference gradient of the closed-form objective there;
- one step against a Gauss–Newton step from a finite-difference Jacobian, with and without a
  held coordinate;
- the judge's FK is not the fast path's own compiled code;
- the disk cache (a second build compiles nothing; a changed structure misses) and the
  fallback to CasADi's virtual machine when there is no C compiler.
"""

from __future__ import annotations

import math
import warnings

import casadi as ca
import numpy as np
import pytest
from finite_differences import central_gradient, central_jacobian

from nlpik.compiled import cache
from nlpik.figure.builtin import chain, octopus
from nlpik.goals import PoseGoal, PositionGoal, random_reachable_goals
from nlpik.kinematics.fk import kinematics
from nlpik.problem.builder import build_problem
from nlpik.solvers import solve
from nlpik.solvers.fastpath import build, certificate, step

QUIET = {"history": False}


@pytest.fixture()
def cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("NLPIK_CACHE_DIR", str(tmp_path))
    return tmp_path / "compiled"


def planar_tip(theta: np.ndarray, link: float = 0.5) -> np.ndarray:
    """Tip of the planar two-link chain (links ``link`` along x, joints about z), written here."""
    a, b = theta
    return np.array(
        [link * (math.cos(a) + math.cos(a + b)), link * (math.sin(a) + math.sin(a + b)), 0.0]
    )


def test_planar_two_link_matches_the_closed_form():
    fig = chain(2, axes="z", limit=3.0)
    pr = build_problem(fig, [PositionGoal("tip", (0.6, 0.3, 0.0))], tolerances={"position": 1e-9})
    rng = np.random.default_rng(3)
    for _ in range(5):
        target = np.array([*rng.uniform(-0.6, 0.6, 2), 0.0])
        p = pr.pack([PositionGoal("tip", tuple(target))])
        res = solve(pr, "fastpath", QUIET, q0=np.array([0.3, 0.4]), p=p)
        assert res.success
        d = np.linalg.norm(target[:2])
        # law of cosines: cos θ₂ = (d² − 2·0.25) / (2·0.25); θ₁ = atan2(y, x) − θ₂/2
        th2 = math.acos((d * d - 0.5) / 0.5)
        closed = [
            np.array([math.atan2(target[1], target[0]) - s * th2 / 2, s * th2]) for s in (1, -1)
        ]
        err = min(np.linalg.norm(np.angle(np.exp(1j * (res.q - c)))) for c in closed)
        assert err < 1e-7
        assert np.linalg.norm(planar_tip(res.q) - target) <= 1e-9


def test_start_on_a_limit_is_released():
    # joint 1 starts on its lower limit; the solution bends it the other way
    fig = chain(2, axes="z", limit=1.5)
    target = planar_tip(np.array([0.2, 1.2]))
    pr = build_problem(fig, [PositionGoal("tip", tuple(target))], tolerances={"position": 1e-8})
    res = solve(
        pr, "fastpath", {**QUIET, "restarts": False, "attempt_iter": 100}, q0=np.array([0.0, -1.5])
    )
    assert res.success, res.message
    assert np.linalg.norm(planar_tip(res.q) - target) <= 1e-8


def test_bound_active_solution_satisfies_kkt():
    # joints limited to ±0.5: a target 0.57 m from the base needs a bend of 2·acos(0.57) ≈ 1.9 rad,
    # so the nearest reachable point has the bend on its limit and the arm pointing at the target
    fig = chain(2, axes="z", limit=0.5)
    target = np.array([0.55, 0.15, 0.0])
    pr = build_problem(fig, [PositionGoal("tip", tuple(target))])
    res = solve(
        pr, "fastpath", {**QUIET, "restarts": False, "attempt_iter": 200}, q0=np.array([0.1, 0.1])
    )
    assert not res.success
    q = res.q
    assert abs(q[1]) == pytest.approx(0.5, abs=1e-12)
    assert q[0] == pytest.approx(math.atan2(target[1], target[0]) - q[1] / 2, abs=1e-6)

    def f(th):
        return float(np.sum((planar_tip(th) - target) ** 2))

    g = central_gradient(f, q)
    assert abs(g[0]) < 1e-6  # free coordinate: stationary
    # on the upper limit the gradient points up (descent would leave the box), on the lower one down
    assert g[1] * np.sign(q[1]) < -1e-3


def _step_problem(n=4):
    if n == "tree":  # two arms, a position goal on each: 6 rows, 8 columns, J itself
        fig = octopus(2, 4)
        goals, q_star = random_reachable_goals(fig, ["position:arm0_tip", "position:arm1_tip"], 5)
    else:
        fig = chain(n, axes="zy", limit=3.0)
        goals, q_star = random_reachable_goals(fig, ["pose:tip"], 5)
    return build_problem(fig, goals), q_star


def _one_step(pr, q, lo, hi, lam, form="sx"):
    init, stp, lay, _ = step.build_step(pr, passes=1, form=form)
    opts = dict(
        lam0=lam,
        lam_up=4.0,
        lam_down=1.0,
        lam_min=lam,
        lam_max=1e30,
        max_step=1e9,
        xtol=0.0,
        tol=0.0,
    )
    P = np.concatenate(
        [pr.p0, lo, hi, [1e-12] * len(certificate.MEASURES), [opts[k] for k in step.OPTIONS], [1]]
    )
    X0 = np.asarray(init(q, P)).ravel()
    X1 = np.asarray(stp(X0, P)).ravel()
    return X1[: pr.dof]


@pytest.mark.parametrize("form", ["sx", "mx"])
# 9 rows: J itself (n = 4: the columns' normal system), its factors T K (n = 12); a tree: J
# itself through the rows' normal system
@pytest.mark.parametrize("n", [4, 12, "tree"])
def test_step_is_the_damped_gauss_newton_step_of_a_finite_difference_jacobian(form, n):
    pr, q_star = _step_problem(n)
    n = pr.dof
    rfun = ca.Function("r", [pr.x, pr.p], [pr.residual])
    q = q_star + 0.05 * np.cos(np.arange(n))  # near the solution: the step is accepted

    def r(th):
        return np.asarray(rfun(th, pr.p0)).ravel()

    J = central_jacobian(r, q)
    mu = 0.05  # the damping μ = λ f: λ chosen so that μ is 0.05
    lam = mu / float(r(q) @ r(q))
    lo, hi = np.full(n, -3.0), np.full(n, 3.0)
    expected = q - np.linalg.solve(J.T @ J + mu * np.eye(n), J.T @ r(q))
    np.testing.assert_allclose(_one_step(pr, q, lo, hi, lam, form), expected, atol=1e-7)
    # coordinate 2 on a limit with the gradient pushing it outward: held, the others re-solved
    g = J.T @ r(q)
    if g[2] < 0:
        hi[2] = q[2]
    else:
        lo[2] = q[2]
    free = [k for k in range(n) if k != 2]
    Jf = J[:, free]
    expected = q.copy()
    expected[free] -= np.linalg.solve(Jf.T @ Jf + mu * np.eye(n - 1), Jf.T @ r(q))
    got = _one_step(pr, q, lo, hi, lam, form)
    np.testing.assert_allclose(got, expected, atol=1e-7)
    assert got[2] == q[2]


def test_second_build_loads_from_disk_and_a_changed_structure_misses(cache_dir, monkeypatch):
    fig = chain(3, axes="zy")
    pr = build_problem(fig, [PositionGoal("tip", (0.5, 0.2, 0.1))])
    first = build.compiled_loop(pr, compile="wait")
    assert first.compiled
    files = sorted(cache_dir.glob("*.so"))
    assert len(files) == 1
    # a second build of the same structure (new problem object, other targets) compiles nothing
    monkeypatch.setattr(
        step, "build_step", lambda *a, **k: pytest.fail("rebuilt a cached artefact")
    )
    pr2 = build_problem(fig, [PositionGoal("tip", (0.1, 0.4, 0.2))])
    again = build.compiled_loop(pr2)
    assert again.compiled and again.key == first.key
    res = solve(pr2, "fastpath", QUIET)
    assert res.success
    monkeypatch.undo()
    monkeypatch.setenv("NLPIK_CACHE_DIR", str(cache_dir.parent))
    # another goal kind on the same figure: another artefact
    pr3 = build_problem(fig, [PoseGoal.from_quat("tip", (0.5, 0.2, 0.1), (1, 0, 0, 0))])
    other = build.compiled_loop(pr3, compile="wait")
    assert other.key != first.key
    assert len(sorted(cache_dir.glob("*.so"))) == 2


def test_without_a_compiler_it_runs_in_the_vm_and_says_so_once(cache_dir, monkeypatch):
    monkeypatch.setenv("CC", "nlpik-no-such-compiler")
    cache.forget_warnings()
    fig = chain(3, axes="zy")
    target = (0.4, 0.3, 0.1)
    pr = build_problem(fig, [PositionGoal("tip", target)])
    with pytest.warns(RuntimeWarning, match="CasADi's VM"):
        res = solve(pr, "fastpath", {**QUIET, "compile": "wait"})
    assert res.success and "CasADi VM" in res.message
    tip = kinematics(fig).pose(res.q, "tip")[:3, 3]
    assert np.linalg.norm(tip - target) <= 1e-3
    assert not list(cache_dir.glob("*.so"))
    pr2 = build_problem(fig, [PoseGoal.from_quat("tip", target, (1, 0, 0, 0))])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        solve(pr2, "fastpath", {**QUIET, "compile": "wait"})  # no second warning


def test_without_a_compiler_the_answers_are_the_compiled_ones(tmp_path, monkeypatch):
    """The VM runs the same step as the compiled library: same joints, iterations and status on
    each target (restarts included), only slower."""
    fig = chain(6, axes="zy")
    goals, _ = random_reachable_goals(fig, ["pose:tip"], 11)
    pr_c = build_problem(fig, goals)
    targets = [random_reachable_goals(fig, ["pose:tip"], 20 + i)[0] for i in range(6)]
    monkeypatch.setenv("NLPIK_CACHE_DIR", str(tmp_path / "with"))
    runs = {}
    runs["compiled"] = [solve(pr_c, "fastpath", {**QUIET, "compile": "wait"}, p=pr_c.pack(g))
                        for g in targets]  # fmt: skip
    monkeypatch.setenv("NLPIK_CACHE_DIR", str(tmp_path / "without"))
    monkeypatch.setenv("CC", "nlpik-no-such-compiler")
    cache.forget_warnings()
    pr_v = build_problem(fig, goals)
    with pytest.warns(RuntimeWarning, match="CasADi's VM"):
        runs["vm"] = [solve(pr_v, "fastpath", {**QUIET, "compile": "wait"}, p=pr_v.pack(g))
                      for g in targets]  # fmt: skip
    for c, v in zip(runs["compiled"], runs["vm"], strict=True):
        assert "compiled" in c.message and "CasADi VM" in v.message
        assert c.success and v.success
        assert (c.iterations, c.raw_status) == (v.iterations, v.raw_status)
        np.testing.assert_allclose(v.q, c.q, rtol=0, atol=1e-9)


def test_history_and_counts():
    fig = chain(3, axes="zy")
    pr = build_problem(fig, [PositionGoal("tip", (0.4, 0.3, 0.1))])
    res = solve(pr, "fastpath", {"history": True})
    assert res.success
    assert len(res.history) == res.iterations + 1  # the start, then every iteration
    assert np.all(np.diff(res.history.objective) <= 0)  # LM accepts only decreasing steps


def test_refuses_hard_goals_and_bad_settings():
    fig = chain(3, axes="zy")
    goal = PositionGoal("tip", (0.4, 0.3, 0.1))
    res = solve(build_problem(fig, [], constraints=[goal]), "fastpath", QUIET)
    assert res.status.value == "refused" and "soft goals and joint limits" in res.message
    res = solve(build_problem(fig, [goal]), "fastpath", {**QUIET, "max_step": -1.0})
    assert res.status.value == "error" and "max_step" in res.message


@pytest.mark.parametrize("orientation_first", [0.5, 1.0])
def test_the_objective_reported_is_f_at_the_returned_joints(orientation_first):
    fig = chain(12, axes="zy")
    goals, _ = random_reachable_goals(fig, ["pose:tip"], 31)
    pr = build_problem(fig, goals)
    res = solve(pr, "fastpath", {**QUIET, "orientation_first": orientation_first})
    assert res.success
    f = ca.Function("f", [pr.x, pr.p], [pr.f])  # evaluated apart from the problem's cache
    assert res.objective == pytest.approx(float(f(res.q, pr.p0)), rel=1e-9, abs=1e-300)
    assert "f_fn" not in pr.cache.functions()  # the back end's value, not the judge's
    T = np.eye(4)
    T[:3, 3] = (3.0, 0.5, 0.0)  # out of the chain's reach (length 1): f stays positive
    p_far = pr.pack([PoseGoal.from_matrix("tip", T)])
    settings = {**QUIET, "orientation_first": orientation_first, "max_restarts": 2}
    far = solve(pr, "fastpath", settings, p=p_far)
    assert not far.success and far.objective > 1.0
    assert far.objective == pytest.approx(float(f(far.q, p_far)), rel=1e-9)


def test_the_judge_evaluates_the_kinematics_own_fk_not_the_fast_paths_code():
    """A back end is not judged by its own code: after a compiled fast-path solve the judge's FK
    is still the kinematics' Function, not one loaded from the fast path's library."""
    fig = chain(9, axes="zy")
    goals, _ = random_reachable_goals(fig, ["position:tip"], 4)
    pr = build_problem(fig, goals)
    res = solve(pr, "fastpath", {**QUIET, "compile": "wait"})
    assert res.success and "compiled" in res.message
    judge_fk = pr.cache.functions()["fk_sites"].fn
    assert judge_fk.class_name() != "External"
    assert judge_fk.name() == kinematics(fig).sites_fn.name()


def test_a_step_too_long_to_write_out_takes_the_matrix_form(cache_dir, monkeypatch):
    """Beyond the size limit the loop is built from matrix operations; it still solves the
    planar arm of the closed form, compiled (on request) and in the VM."""
    monkeypatch.setattr(build, "MAX_COMPILE_INSTRUCTIONS", 10)
    fig = chain(12, axes="zy")
    goals, _ = random_reachable_goals(fig, ["pose:tip"], 8)
    pr = build_problem(fig, goals)
    loop = build.compiled_loop(pr, compile="always")
    assert loop.compiled and loop.form == "mx"
    res = solve(pr, "fastpath", {**QUIET, "compile": "always"})
    assert res.success
    T = kinematics(fig).pose(res.q, "tip")
    goal = goals[0]
    assert np.linalg.norm(T[:3, 3] - np.asarray(goal.target)) <= pr.tolerances["position"]
    for f in cache_dir.glob("*.so"):
        f.unlink()
    cache.forget_warnings()
    with pytest.warns(RuntimeWarning, match="more than the 10"):
        vm = build.compiled_loop(pr, compile="wait")
    assert not vm.compiled and vm.form == "mx"
    assert solve(pr, "fastpath", {**QUIET, "compile": "wait"}).success
    vm = build.compiled_loop(pr)  # the default: at once in the VM form (no background here)
    assert not vm.compiled and vm.form == "vm" and vm.pending is None
    assert solve(pr, "fastpath", QUIET).success
