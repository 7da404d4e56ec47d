"""Where a solve's time goes: function evaluations against the back end's own work."""

from __future__ import annotations

import time

import numpy as np
import pytest

from nlpik.figure.builtin import chain
from nlpik.goals import random_reachable_goals
from nlpik.problem import build_problem
from nlpik.solvers import solve
from nlpik.solvers.base import _REGISTRY, Solver, register
from nlpik.solvers.result import RawResult, Status

EVAL_SLEEP = 0.01  # [s] each f evaluation takes (a spy makes it slow)
OWN_SLEEP = 0.03  # [s] the fake back end's own work


class SlowEvaluations(Solver):
    """Three f evaluations, then its own work."""

    name = "test-slow-evaluations"
    family = "test"

    def run(self, problem, prepared, q0, p, settings, recorder):
        f = problem.fast("f_fn")
        for _ in range(3):
            f(q0, p)
        time.sleep(OWN_SLEEP)
        return RawResult(q0, Status.LOCAL_MINIMUM, "done", iterations=1)


@pytest.fixture
def slow_problem():
    register(SlowEvaluations)
    fig = chain(3)
    goals, _ = random_reachable_goals(fig, ["position:tip"], 3)
    problem = build_problem(fig, goals)
    bf = problem.fast("f_fn")
    fast = bf.eval

    def slow():
        time.sleep(EVAL_SLEEP)
        fast()

    bf.eval = slow
    yield problem
    bf.eval = fast
    _REGISTRY.pop(SlowEvaluations.name, None)


def test_timed_evaluations_are_split_from_the_back_ends_own_work(slow_problem):
    r = solve(slow_problem, SlowEvaluations.name, {"time_evals": True})
    assert r.eval_stats["f_fn"]["n"] >= 3 and r.eval_stats["f_fn"]["eval"]
    assert 3 * EVAL_SLEEP <= r.eval_time < 3 * EVAL_SLEEP + 0.02
    own = r.solve_time - r.eval_time
    assert OWN_SLEEP <= own < OWN_SLEEP + 0.02
    assert slow_problem.fast("f_fn").eval.__name__ == "slow"  # the timer put the original back


def test_without_time_evals_nothing_is_timed(slow_problem):
    r = solve(slow_problem, SlowEvaluations.name)
    assert np.isnan(r.eval_time) and r.eval_stats == {}


def test_nlpsol_back_ends_report_casadis_own_per_function_times():
    fig = chain(7)
    goals, _ = random_reachable_goals(fig, ["pose:tip"], 5)
    problem = build_problem(fig, goals)
    for name, part in (("ipopt", "nlp_hess_l"), ("sqp-gauss-newton", "QP")):
        r = solve(problem, name)
        assert part in r.eval_stats, (name, sorted(r.eval_stats))
        evals = {k for k, v in r.eval_stats.items() if v["eval"]}
        assert evals and all(k.startswith("nlp_") for k in evals)
        # a QP is the back end's own work
        assert not r.eval_stats.get("QP", {"eval": False})["eval"]
        assert 0 < r.eval_time < r.solve_time
        assert r.eval_stats["nlp_grad_f" if name == "ipopt" else "nlp_jac_fg"]["n"] >= r.iterations
