"""solve_many re-targets one built problem: the same answers as solve() per target."""

from __future__ import annotations

import numpy as np
import pytest

from nlpik.errors import SolverError
from nlpik.figure.builtin import chain
from nlpik.goals import random_reachable_goals
from nlpik.problem import build_problem
from nlpik.solvers import solve, solve_many


def test_targets_as_goals_pairs_or_parameters_give_what_solve_gives():
    fig = chain(5)
    batch = [random_reachable_goals(fig, ["position:tip", "position:mid"], s)[0] for s in range(4)]
    problem = build_problem(fig, batch[0])
    forms = [batch[0], (batch[1], []), problem.pack(batch[2]), batch[3]]
    results = solve_many(problem, forms, solver="dls")
    for goals, r in zip(batch, results, strict=True):
        alone = solve(problem, "dls", p=problem.pack(goals))
        np.testing.assert_array_equal(r.q, alone.q)  # deterministic back end, same start
        assert r.success == alone.success


def test_warm_start_starts_each_solve_from_the_previous_joints():
    fig = chain(5)
    batch = [random_reachable_goals(fig, ["position:tip"], s)[0] for s in range(3)]
    problem = build_problem(fig, batch[0])
    warm = solve_many(problem, batch, solver="dls", warm_start=True)
    again = solve(problem, "dls", q0=warm[0].q, p=problem.pack(batch[1]))
    np.testing.assert_array_equal(warm[1].q, again.q)
    with pytest.raises(SolverError, match="a target is a list of goals"):
        solve_many(problem, [42], solver="dls")
