"""Equal terms in a comparison config: one start budget (restarts for every back end, or a
single start for every back end, auto included) and one stopping rule, stated per row in the
report; what a back end cannot take, and bad statistics settings, are one-line refusals at
--dry-run."""

from __future__ import annotations

import pytest

from nlpik.cli import main
from nlpik.errors import ConfigError
from nlpik.experiments.config import load_config
from nlpik.experiments.equal_terms import MAX_RESTARTS
from nlpik.experiments.runner import run_experiment

BASE = """
[experiment]
name = "terms"
time_limit = 0.5
{experiment}

[[figures]]
name = "chain-3"

[[goal_sets]]
name = "tip"
goals = ["position:tip"]
targets = 2

{solvers}
{report}
"""


def write(tmp_path, experiment="", solvers=None, report=""):
    solvers = solvers or '[[solvers]]\nname = "ipopt"\n\n[[solvers]]\nname = "auto"\n'
    path = tmp_path / "terms.toml"
    path.write_text(BASE.format(experiment=experiment, solvers=solvers, report=report))
    return path


def by_label(cfg):
    return {s.label: s for s in cfg.solvers}


def test_experiment_restarts_true_gives_every_back_end_restarts_within_its_time_limit(tmp_path):
    solvers = by_label(load_config(write(tmp_path, "restarts = true")))
    ipopt, auto = solvers["ipopt"], solvers["auto"]
    assert ipopt.name == "restarts" and ipopt.settings["inner"] == "ipopt"
    assert ipopt.settings["time_limit"] == 0.5 and ipopt.settings["max_restarts"] == MAX_RESTARTS
    assert ipopt.settings["inner_settings"]["max_iter"] == 1000  # the budget of each attempt
    assert "time_limit" not in ipopt.settings["inner_settings"]  # each attempt: what is left
    assert auto.name == "auto" and auto.settings["restarts"] is True


def test_experiment_restarts_false_gives_auto_a_single_start(tmp_path):
    cfg = load_config(write(tmp_path, "restarts = false"))
    solvers = by_label(cfg)
    assert solvers["auto"].settings["restarts"] is False
    assert solvers["ipopt"].name == "ipopt"


def test_restarts_is_a_sweepable_setting_of_any_back_end(tmp_path):
    sweep = '[[solvers]]\nname = "dls"\nsettings = { restarts = [false, true] }\n'
    solvers = by_label(load_config(write(tmp_path, solvers=sweep)))
    assert set(solvers) == {"dls[restarts=false]", "dls[restarts=true]"}
    assert solvers["dls[restarts=false]"].name == "dls"
    assert solvers["dls[restarts=true]"].name == "restarts"
    auto = '[[solvers]]\nname = "auto"\nsettings = { restarts = [false, true] }\n'
    solvers = by_label(load_config(write(tmp_path, solvers=auto)))
    assert [s.settings["restarts"] for s in solvers.values()] == [False, True]


@pytest.mark.parametrize(
    "experiment,solvers,where",
    [
        ("restarts = true", '[[solvers]]\nname = "nlopt-mlsl"\n', "experiment.restarts"),
        (
            "",
            '[[solvers]]\nname = "nlopt-mlsl"\nsettings = { restarts = false }\n',
            "solvers[0].settings.restarts",
        ),
    ],
)
def test_a_back_end_that_cannot_restart_is_refused_equal_start_terms(
    tmp_path, capsys, experiment, solvers, where
):
    path = write(tmp_path, experiment, solvers)
    with pytest.raises(ConfigError, match="nlopt-mlsl.*cannot be given equal start terms"):
        load_config(path)
    assert main(["run", str(path), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and where in err[0] and "draws its own" in err[0]


@pytest.mark.parametrize(
    "report,needle",
    [
        ("[report]\nshift = 0.0\n", "report.shift: must be a time > 0"),
        ("[report]\nshift = -1e-3\n", "report.shift: must be a time > 0"),
        ("[report]\npenalty = 0.2\n", "report.penalty: 0.2 s is below the study's time limit 0.5"),
        ("[report]\nsmear = 1\n", "report.smear: unknown key"),
    ],
)
def test_bad_statistics_settings_are_one_line_refusals_at_dry_run(tmp_path, capsys, report, needle):
    assert main(["run", str(write(tmp_path, report=report)), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err


def test_the_penalty_must_not_be_below_a_back_ends_own_time_limit(tmp_path):
    solvers = '[[solvers]]\nname = "ipopt"\nsettings = { time_limit = 3.0 }\n'
    with pytest.raises(ConfigError, match="below the study's time limit 3 s"):
        load_config(write(tmp_path, solvers=solvers, report="[report]\npenalty = 2.0\n"))


def test_stop_tolerances_are_the_problems_tolerances_not_a_key_of_their_own(tmp_path):
    # every back end stops on the tolerances success is judged on: no second set to disagree
    with pytest.raises(ConfigError, match="experiment.stop_tolerances: unknown key"):
        load_config(write(tmp_path, "stop_tolerances = { position = 1e-9 }"))


def test_the_report_states_each_rows_starts_and_takes_the_configs_shift_and_penalty(tmp_path):
    path = write(
        tmp_path,
        "restarts = true",
        '[[solvers]]\nname = "dls"\n\n[[solvers]]\nname = "auto"\nlabel = "auto"\n',
        "[report]\nshift = 1e-3\npenalty = 4.0\n",
    )
    from nlpik.reports.report import write_report

    run_experiment(load_config(path), tmp_path / "run", progress=False)
    md = (write_report(tmp_path / "run", tmp_path / "rep", ("md",)) / "README.md").read_text()
    assert "a shift of 1 ms (given)" in md and "every failed solve counts at the penalty 4 s" in md
    lines = md.splitlines()
    at = lines.index("### Per solver") + 2
    table = lines[at : next(i for i in range(at, len(lines)) if not lines[i].startswith("|"))]
    head, rows = table[0].split(" | "), {r.split(" | ")[0]: r.split(" | ") for r in table[2:]}
    starts = head.index("starts")
    assert set(rows) == {"| auto", "| dls"}
    assert all(r[starts].startswith("restarts ≤ 0.5 s (median ") for r in rows.values()), rows


def test_back_ends_run_inside_restarts_solve_their_cases(tmp_path):
    # the wrapper's resolved settings (its common tol among them) must resolve again in the worker
    solvers = '[[solvers]]\nname = "ipopt"\n\n[[solvers]]\nname = "dls"\n'
    out = run_experiment(
        load_config(write(tmp_path, "restarts = true", solvers)),
        progress=False,
        out=tmp_path / "run",
    )
    res = out.results
    assert set(res["solver"]) == {"restarts"} and len(res) == 4
    assert (res["status"] == "success").all(), res[["solver_label", "status", "message"]]
