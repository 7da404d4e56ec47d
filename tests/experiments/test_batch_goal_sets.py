"""Goal sets with ``batch = true`` run their targets as batches and give every case its row."""

from __future__ import annotations

import numpy as np
import pytest

from nlpik.batch import solve_batch
from nlpik.errors import ConfigError
from nlpik.experiments.config import load_config
from nlpik.experiments.runner import run_experiment
from nlpik.experiments.worker import build, target_goals

CONFIG = """
[experiment]
name = "batched"
time_limit = 1.0
history = false

[[figures]]
name = "chain-7"

[[goal_sets]]
name = "many"
goals = ["pose:tip"]
targets = 24
seed = 5
batch = {BATCH}

[[goal_sets]]
name = "one_by_one"
goals = ["position:tip"]
targets = 3

[starts]
kinds = ["rest"]

[[solvers]]
name = "auto"

[[solvers]]
name = "dls"
settings = { max_iter = 40 }
"""


def _config(tmp_path, batch="true"):
    path = tmp_path / "c.toml"
    path.write_text(CONFIG.replace("{BATCH}", batch))
    return load_config(path)


def test_batched_cases_get_the_rows_of_one_batch(tmp_path):
    cfg = _config(tmp_path)
    out = run_experiment(cfg, tmp_path / "run", progress=False)
    res = out.results
    assert len(res) == 2 * 24 + 2 * 3 and out.n_run == len(res)
    many = res[res["goal_set"] == "many"]
    assert set(many["worker"]) == {"batch"}
    assert set(res[res["goal_set"] == "one_by_one"]["worker"]) == {"serial"}
    # the auto rows are solve_batch's answers for the same targets, from the case's start
    spec = next(c for c in _cases(cfg) if c.problem.goal_set.name == "many").problem
    b = build(spec)
    P = np.array([b.problem.pack(*target_goals(spec, b.figure, t)) for t in range(24)])
    want = solve_batch(b.problem, P, q0=b.figure.rest, starts="random", index=np.arange(24))
    auto = many[many["solver"] == "auto"].sort_values("target")
    np.testing.assert_array_equal(np.vstack(auto["q"].to_list()), want.q)
    assert list(auto["status"]) == list(want.statuses)
    assert auto["message"].str.contains("no time_limit").all()
    dls = many[many["solver"] == "dls"]
    assert (dls["iterations"] <= 40).all() and not dls["message"].str.contains("no time").any()


def test_a_subset_of_targets_keeps_each_targets_answer(tmp_path):
    """Restarts are drawn from the case's target index: a resumed group gets the same rows."""
    cfg = _config(tmp_path)
    spec = next(c for c in _cases(cfg) if c.problem.goal_set.name == "many").problem
    b = build(spec)
    P = np.array([b.problem.pack(*target_goals(spec, b.figure, t)) for t in range(24)])
    whole = solve_batch(b.problem, P, starts="random", settings={"fast_settings": {"seed": 3}})
    part = solve_batch(
        b.problem,
        P[10:],
        starts="random",
        index=np.arange(10, 24),
        settings={"fast_settings": {"seed": 3}},
    )
    np.testing.assert_array_equal(part.q, whole.q[10:])
    np.testing.assert_array_equal(part.index, np.arange(10, 24))
    assert whole.attempts[10:].max() > 1


@pytest.mark.parametrize(
    ("batch", "match"),
    [
        ('"yes"', r"goal_sets\[0\]\.batch: must be true, false or a table"),
        ("{ block = 0 }", r"goal_sets\[0\]\.batch\.block.*must be >= 1"),
        ('{ starts = "near" }', r"goal_sets\[0\]\.batch\.starts"),
        ("{ slots = 3 }", r"goal_sets\[0\]\.batch.*slots"),
    ],
)
def test_bad_batch_tables_name_the_key(tmp_path, batch, match):
    with pytest.raises(ConfigError, match=match):
        _config(tmp_path, batch)


def _cases(cfg):
    from nlpik.experiments.cases import expand

    return expand(cfg)
