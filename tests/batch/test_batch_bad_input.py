"""Bad input to a batch is refused before any work, naming what is wrong and what is valid."""

from __future__ import annotations

import numpy as np
import pytest

from nlpik.batch import solve_batch
from nlpik.batch import worker as worker_module
from nlpik.errors import BatchError
from nlpik.goals import PositionGoal, random_reachable_goals
from nlpik.problem.builder import build_problem


@pytest.fixture(scope="module")
def pr_P(chain7):
    pr = build_problem(chain7, random_reachable_goals(chain7, ["pose:tip"], 0)[0])
    P = np.array([pr.pack(random_reachable_goals(chain7, ["pose:tip"], s)[0]) for s in range(30)])
    return pr, P


@pytest.fixture()
def nothing_runs(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("a block solver was built")

    monkeypatch.setattr(worker_module.BlockSolver, "__init__", boom)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda P: P[:, :5], r"N x 12 array .*pose:tip \(columns 0-11: weight, target 3"),
        (lambda P: P[0], r"N x 12 array"),
        (lambda P: np.where(np.arange(30)[:, None] == 4, np.inf, P), r"non-finite target in row 4"),
        (lambda P: P * np.where(np.arange(30)[:, None] == 2, -1, 1), r"negative weight in row 2"),
        (lambda P: P[:0], r"targets is empty"),
        (lambda P: [[PositionGoal("tip", (0, 0, 0))]], r"targets\[0\]: .*pose:tip"),
    ],
)
def test_bad_targets_are_refused_before_solving(pr_P, nothing_runs, change, match):
    pr, P = pr_P
    with pytest.raises(BatchError, match=match):
        solve_batch(pr, change(P.copy()))


def test_many_bad_rows_are_named_then_counted(pr_P, nothing_runs):
    pr, P = pr_P
    P = P.copy()
    P[::2, 3] = np.nan
    with pytest.raises(BatchError, match=r"15 of 30 .*rows 0, 2, 4, .*, 18 and 5 more"):
        solve_batch(pr, P)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"q0": np.zeros(3)}, r"q0 must be one joint vector \(7 entries"),
        ({"q0": np.full((30, 7), np.nan)}, r"non-finite q0 in rows 0, 1"),
        ({"starts": "nearest"}, r"starts must be one of \('random', 'shared', 'library'\)"),
        ({"block": 0}, r"block must be an integer >= 1"),
        ({"workers": 1.5}, r"workers must be an integer"),
        ({"bad_rows": "skip"}, r"bad_rows must be one of \('refuse', 'mark'\)"),
        ({"settings": {"time_limit": 0.5}}, r"time_limit is not taken"),
        ({"settings": {"fast_settings": {"time_limit": 0.5}}}, r"time_limit is not taken"),
        ({"settings": {"tolerance": 1}}, r"unknown setting 'tolerance'"),
        ({"solver": "ipopd"}, r"unknown solver 'ipopd' \(did you mean 'ipopt'\?\)"),
    ],
)
def test_bad_options_are_refused_before_solving(pr_P, nothing_runs, kwargs, match):
    pr, P = pr_P
    with pytest.raises(Exception, match=match):
        solve_batch(pr, P, **kwargs)


def test_marked_rows_are_refused_and_the_rest_solved(pr_P):
    pr, P = pr_P
    P = P.copy()
    P[5, 4] = np.nan
    Q0 = np.tile(pr.figure.rest, (30, 1))
    Q0[9, 0] = np.inf
    res = solve_batch(pr, P, q0=Q0, bad_rows="mark", starts="random")
    assert list(res.statuses[[5, 9]]) == ["refused", "refused"]
    assert res.reason[9] == "bad input: non-finite q0"
    assert np.isnan(res.errors["pose:tip"]["position"][[5, 9]]).all()
    assert res.success[np.setdiff1d(np.arange(30), [5, 9])].all()
