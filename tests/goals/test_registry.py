"""A goal kind describes itself: a kind defined in one class and registered is parsed inline and
from tables, checked against a figure, drawn as a reachable target, built into a problem, solved
and accepted by experiment configs — with no other module edited."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pytest

from nlpik.errors import GoalError
from nlpik.figure import chain
from nlpik.goals import (
    GOAL_KINDS,
    Goal,
    goal_from_dict,
    parse_goal,
    random_reachable_goals,
    register_goal,
)
from nlpik.goals.base import check_site, check_weight
from nlpik.problem import build_problem
from nlpik.solvers import solve


@dataclass(frozen=True)
class HeightGoal(Goal):
    """A made-up kind: the site's origin at height ``z`` [m] (r = p_z − z)."""

    site: str
    z: tuple[float]
    weight: float = 1.0

    kind = "height"
    inline = "height:SITE:z"

    def __post_init__(self):
        object.__setattr__(self, "site", check_site("height goal", self.site))
        object.__setattr__(self, "z", (float(np.ravel(self.z)[0]),))
        object.__setattr__(self, "weight", check_weight(self.name, self.weight))

    def values(self):
        return np.array(self.z)

    def residual(self, ctx, v):
        _, p = ctx.frame(self.site)
        return ca.vertcat(p[2] - v[0])

    def errors(self, R, p, q):
        return {"distance": abs(float(p[2]) - self.z[0])}

    def with_values(self, values):
        return HeightGoal(self.site, (float(values[0]),), self.weight)

    @classmethod
    def reachable(cls, figure, site, R, p, rng, weight=1.0, **options):
        return cls(site, (float(p[2]),), weight)


@pytest.fixture
def height_kind():
    register_goal(HeightGoal)
    yield HeightGoal
    GOAL_KINDS.pop("height")


def test_a_registered_kind_is_parsed_inline_and_from_a_table(height_kind):
    assert parse_goal("height:tip:0.25@2") == (HeightGoal("tip", (0.25,), 2.0), False)
    goal, hard = goal_from_dict({"kind": "height", "site": "tip", "z": [0.25], "hard": True})
    assert goal == HeightGoal("tip", (0.25,)) and hard
    with pytest.raises(GoalError, match="unknown key"):
        goal_from_dict({"kind": "height", "site": "tip", "z": [0.25], "target": [0, 0, 0]})


def test_a_registered_kind_is_drawn_built_solved_and_checked(height_kind):
    fig = chain(5)
    goals, q = random_reachable_goals(fig, ["height:tip", "position:mid"], 3)
    assert isinstance(goals[0], HeightGoal)
    problem = build_problem(fig, goals)
    errors, _, ok = problem.assess(q)
    assert ok and errors[0]["distance"] < 1e-12  # the generating pose meets it exactly
    result = solve(problem, "ipopt", q0=fig.rest)
    assert result.success and result.goal_errors[0]["distance"] < 1e-3
    with pytest.raises(GoalError, match="no site 'hand'"):
        build_problem(fig, [HeightGoal("hand", (0.1,))])


def test_an_experiment_config_takes_a_registered_kind(height_kind, tmp_path):
    from nlpik.experiments.config import load_config

    cfg = tmp_path / "c.toml"
    cfg.write_text(
        '[experiment]\nname = "h"\n[[figures]]\nname = "chain-5"\n'
        '[[goal_sets]]\nname = "g"\ngoals = ["height:tip"]\ntargets = 2\n'
        '[[solvers]]\nname = "ipopt"\n'
    )
    config = load_config(cfg)
    assert config.goal_sets[0].template == ({"kind": "height", "site": "tip"},)
