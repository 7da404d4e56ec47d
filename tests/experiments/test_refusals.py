"""(solver, goal set) pairs a back end does not take are found from the config, before anything
runs: listed by --dry-run, recorded as 'refused' (not run, not failures) by a run, shown apart by
show and report."""

from __future__ import annotations

import pandas as pd
import pytest

from nlpik.cli import main
from nlpik.experiments import load_config, run_experiment
from nlpik.experiments.refusals import find_refusals

CONFIG = """
[experiment]
name = "refusals"
time_limit = 5.0

[[figures]]
name = "chain-3"

[[goal_sets]]
name = "soft"
goals = ["pose:tip"]
targets = 2

[[goal_sets]]
name = "hard"
goals = ["pose:tip", "position:tip"]
hard = [1]
targets = 2

[[goal_sets]]
name = "slab"
goals = ["position:tip"]
hard_tolerance = 1e-3
hard = [0]
targets = 1

[[solvers]]
name = "ipopt"

[[solvers]]
name = "zhao-badler"

[[solvers]]
name = "ccd"

[[solvers]]
name = "nlopt-mma"

[[solvers]]
name = "restarts"
label = "restarts-ccd"
settings = { inner = "ccd" }
"""


@pytest.fixture
def config(tmp_path):
    path = tmp_path / "refusals.toml"
    path.write_text(CONFIG)
    return path


def test_refused_pairs_are_found_from_the_config_alone(config):
    refused = {(r.goal_set, r.solver_label): r.reason for r in find_refusals(load_config(config))}
    # what solve() would refuse: pose goals for ccd (and restarts around it), hard goals for
    # zhao-badler, the hard equality rows for nlopt-mma (but not the hard slab, an inequality)
    assert set(refused) == {
        ("soft", "ccd"),
        ("hard", "ccd"),
        ("slab", "ccd"),
        ("soft", "restarts-ccd"),
        ("hard", "restarts-ccd"),
        ("slab", "restarts-ccd"),
        ("hard", "zhao-badler"),
        ("slab", "zhao-badler"),
        ("hard", "nlopt-mma"),
    }
    assert "goal kinds 'position' only" in refused[("soft", "ccd")]
    assert "hard goals ['position:tip']" in refused[("hard", "zhao-badler")]
    assert (
        "equality rows" in refused[("hard", "nlopt-mma")]
        and "'nlopt-mma'" not in refused[("hard", "nlopt-mma")].split("Use one")[1]
    )


def test_dry_run_lists_the_refused_pairs_and_runs_nothing(config, tmp_path, capsys):
    assert main(["run", str(config), "--dry-run", "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "9 refused (figure, goal set, solver) pairs" in out
    assert "25 cases, 15 of them refused (recorded, not run)" in out
    assert not (tmp_path / "out").exists()


def test_a_run_records_refusals_without_running_them_and_reports_show_them_apart(
    config, tmp_path, capsys
):
    out = tmp_path / "run"
    res = run_experiment(load_config(config), out, progress=False).results
    refused = res[res.status == "refused"]
    assert len(refused) == 15 and not refused.success.any()
    assert refused.solve_time.isna().all() and (refused.iterations == 0).all()  # nothing ran
    assert (refused.worker == "runner").all()
    ran = res[res.status != "refused"]
    assert len(ran) == 10 and ran.solve_time.notna().all()

    from nlpik.reports.tables import success_table

    # rates are over the cases that ran: ccd ran none, so it has no row at all
    table = success_table(res).set_index("solver_label")
    assert "ccd" not in table.index
    expected = ran.groupby("solver_label")["success"].mean()
    pd.testing.assert_series_equal(table["rate"], expected.rename("rate"), check_names=False)

    assert main(["show", str(out)]) == 0
    shown = capsys.readouterr().out
    assert "refused (not run)" in shown and "chain-3/hard" in shown

    assert main(["report", str(out), "--out", str(tmp_path / "report"), "--format", "md"]) == 0
    text = (tmp_path / "report" / "README.md").read_text()
    assert "### Refused" in text and "15 case(s) refused" in text


@pytest.mark.parametrize("solver", ["nlopt-mma", "nlopt-ccsaq"])
def test_an_inequality_only_back_end_alone_is_refused_equality_rows(tmp_path, solver):
    # With no other back end in the config nothing else builds the problem first: the refusal
    # must come from the inequality-only back end itself (hard pose goals are equality rows; a
    # hard slab and a linear row with bounds are inequalities; a linear row with eq is an equality)
    text = CONFIG.split("[[solvers]]")[0] + (
        '[[goal_sets]]\nname = "lin-eq"\ngoals = ["position:tip"]\ntargets = 1\n'
        'linear = [{ coeffs = { j0 = 1.0, j1 = -1.0 }, eq = 0.0, name = "same" }]\n\n'
        '[[goal_sets]]\nname = "lin-ineq"\ngoals = ["position:tip"]\ntargets = 1\n'
        'linear = [{ coeffs = { j0 = 1.0 }, lb = -1.0, ub = 1.0, name = "box" }]\n\n'
        f'[[solvers]]\nname = "{solver}"\n'
    )
    path = tmp_path / "alone.toml"
    path.write_text(text)
    refused = {r.goal_set: r.reason for r in find_refusals(load_config(path))}
    assert set(refused) == {"hard", "lin-eq"}, refused
    assert "equality rows" in refused["hard"] and "equality rows" in refused["lin-eq"]
    assert main(["run", str(path), "--dry-run", "--out", str(tmp_path / "out")]) == 0
