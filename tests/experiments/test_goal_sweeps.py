"""Goal weights, success tolerances and the hard tolerance sweep like solver settings: one goal
set per combination, each its own problem."""

from __future__ import annotations

import re

import pytest

from nlpik.errors import ConfigError
from nlpik.experiments import expand, load_config
from nlpik.experiments.cases import expand_problems
from nlpik.experiments.worker import build

CONFIG = """
[experiment]
name = "sweeps"
[[figures]]
name = "chain-3"
[[goal_sets]]
name = "tip"
goals = ["position:tip", {{ kind = "position", site = "mid", weight = {weight} }}]
tolerances = {{ position = {tol} }}
hard_tolerance = {hard}
targets = 2
[[solvers]]
name = "ipopt"
"""


def _config(tmp_path, weight="[0.1, 10]", tol="[1e-3, 1e-5]", hard="0.0"):
    path = tmp_path / "sweeps.toml"
    path.write_text(CONFIG.format(weight=weight, tol=tol, hard=hard))
    return load_config(path)


def test_weights_and_tolerances_sweep_into_one_goal_set_each(tmp_path):
    config = _config(tmp_path)
    names = [g.name for g in config.goal_sets]
    assert names == [
        "tip[w1=0.1,position=0.001]",
        "tip[w1=0.1,position=1e-05]",
        "tip[w1=10,position=0.001]",
        "tip[w1=10,position=1e-05]",
    ]
    assert config.goal_sets[2].swept == {"w1": 10.0, "position": 0.001}
    assert len(expand(config)) == 4 * 2
    for spec in expand_problems(config):  # each problem is built with its own weight and tolerance
        problem = build(spec).problem
        weights = [g.weight for g, _ in problem.goals_at()]
        assert weights == [1.0, spec.goal_set.swept["w1"]]
        assert problem.tolerances["position"] == spec.goal_set.swept["position"]


def test_a_single_value_sweeps_nothing_and_keeps_the_name(tmp_path):
    config = _config(tmp_path, weight="2.5", tol="1e-4", hard="[0.0, 1e-3]")
    assert [g.name for g in config.goal_sets] == [
        "tip[hard_tolerance=0]",
        "tip[hard_tolerance=0.001]",
    ]
    assert (
        config.goal_sets[1].hard_tolerance == 1e-3
        and config.goal_sets[1].template[1]["weight"] == 2.5
    )


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"weight": "[]"}, "goals[1].weight: an empty array sweeps over nothing"),
        ({"weight": "[1, -2]"}, "goals[1].weight[1]: must be >= 0"),
        ({"tol": "[1e-3, 0]"}, "tolerances.position[1]: must be > 0"),
        (
            {"tol": '"tight"'},
            "tolerances.position: must be a number (or an array of numbers to sweep)",
        ),
    ],
)
def test_bad_sweeps_name_the_value(tmp_path, kw, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        _config(tmp_path, **kw)
