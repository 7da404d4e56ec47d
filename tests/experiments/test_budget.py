"""A comparison is fair by default: every back end gets the experiment's iteration cap and time
limit unless its entry sets its own; the report states the budget and says who stopped on it."""

from __future__ import annotations

import json

import pandas as pd
from experiment_helpers import chain3_config

from nlpik.experiments import load_config
from nlpik.reports.document import Note, Paragraph
from nlpik.reports.results_section import budget_blocks
from nlpik.solvers import get_solver


def test_every_back_end_gets_the_experiments_iteration_cap_unless_its_entry_sets_one(tmp_path):
    solvers = """
[[solvers]]
name = "nlopt-lbfgs"

[[solvers]]
name = "zhao-badler"

[[solvers]]
name = "dls"
settings = { max_iter = 30 }

[[solvers]]
name = "restarts"
settings = { budget = 0.25 }
"""
    config = load_config(chain3_config(tmp_path, solvers, experiment="max_iter = 400"))
    caps = {s.label: s.settings["max_iter"] for s in config.solvers}
    # the back ends' own defaults differ (200 and 1000): the experiment's cap replaces both
    assert (
        get_solver("nlopt-lbfgs").settings.get("max_iter", 200)
        != get_solver("zhao-badler").settings["max_iter"]
    )
    assert caps == {"nlopt-lbfgs": 400, "zhao-badler": 400, "dls": 30, "restarts": 400}
    restarts = next(s for s in config.solvers if s.name == "restarts")
    assert restarts.settings["time_limit"] == 0.25 and "budget" not in restarts.settings
    default = load_config(chain3_config(tmp_path, solvers, name="default"))
    assert default.experiment.max_iter == 1000
    assert {s.settings["max_iter"] for s in default.solvers if s.name != "dls"} == {1000}


def _rows(
    label: str, n: int, failures: int, status: str, max_iter: int, iterations: int
) -> list[dict]:
    settings = json.dumps({"max_iter": max_iter, "time_limit": 2.0})
    return [
        {
            "solver_label": label,
            "success": i >= failures,
            "status": status if i < failures else "success",
            "iterations": iterations if i < failures else 5,
            "settings": settings,
        }
        for i in range(n)
    ]


def test_the_report_states_the_budget_and_who_stopped_on_the_cap():
    # at the cap, status not max_iter
    res = pd.DataFrame(
        _rows("nlopt-lbfgs", 10, 6, "max_iter", 200, 200)
        + _rows("ipopt", 10, 2, "local_minimum", 200, 40)
        + _rows("dls", 10, 3, "local_minimum", 200, 200)
    )
    blocks = budget_blocks(res)
    (text,) = [b.text for b in blocks if isinstance(b, Paragraph)]
    assert "every solver ran with the same budget, at most 200 iterations and 2 s per solve" in text
    notes = [b.text for b in blocks if isinstance(b, Note)]
    assert len(notes) == 2
    assert any(
        n.startswith("nlopt-lbfgs stopped on its iteration cap (max_iter = 200) in 6 of its 10")
        for n in notes
    )
    assert any(
        n.startswith("dls stopped on its iteration cap (max_iter = 200) in 3 of its 10")
        for n in notes
    )
    uneven = pd.DataFrame(
        _rows("a", 2, 0, "", 200, 1) + _rows("b", 2, 0, "", 200, 1) + _rows("c", 2, 0, "", 50, 1)
    )
    (text,) = [b.text for b in budget_blocks(uneven) if isinstance(b, Paragraph)]
    assert "for every solver but 1" in text and "c: at most 50 iterations" in text
