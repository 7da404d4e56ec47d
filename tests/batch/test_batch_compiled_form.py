"""A batch runs in one form: a large one waits for the compiled library a background build
makes, a small one runs in CasADi's VM; the result says which."""

from __future__ import annotations

import numpy as np

from nlpik.batch import compiled, solve_batch
from nlpik.figure.builtin import chain
from nlpik.goals import random_reachable_goals
from nlpik.problem.builder import build_problem


def _problem():
    fig = chain(3, axes="zy")
    drawn = [random_reachable_goals(fig, ["position:tip"], s)[0] for s in range(4)]
    pr = build_problem(fig, drawn[0])
    P = np.array([pr.pack(g) for g in drawn])
    return pr, P


def test_a_large_batch_waits_for_the_background_build_and_runs_compiled(builds, monkeypatch):
    monkeypatch.setattr(compiled, "WAIT_FROM", 4)
    pr, P = _problem()
    res = solve_batch(pr, P, solver="fastpath")
    assert res.meta["form"] in ("sx", "mx")  # the library, not the VM
    assert len(list(builds.glob("fastpath-*.so"))) == 1
    assert res.success.all()


def test_a_small_batch_runs_in_the_vm_at_once(builds):
    pr, P = _problem()  # 4 targets, far below WAIT_FROM
    res = solve_batch(pr, P, solver="fastpath")
    assert res.meta["form"] == "vm" and res.success.all()
