"""Determinism: the same config and seeds give identical result tables for deterministic back ends,
and run.json records enough (config, overrides, seeds, settings, versions) to run it again."""

from __future__ import annotations

import json

import pandas as pd
from experiment_helpers import chain3_config, comparable

from nlpik.experiments import load_config, run_experiment

SOLVERS = """
[starts]
kinds = ["rest", "random"]
seeds = [0, 1]

[[solvers]]
name = "ipopt"

[[solvers]]
name = "dls"

[[solvers]]
name = "zhao-badler"

[[solvers]]
name = "nlopt-slsqp"

[[solvers]]
name = "sqp-gauss-newton"
"""


def test_the_same_config_and_seeds_give_identical_tables_and_run_json_is_enough_to_rerun(tmp_path):
    cfg = chain3_config(tmp_path, SOLVERS, targets=3)
    overrides = ["goal_sets.0.seed=41", "experiment.time_limit=30"]  # no solve near its time limit
    first = run_experiment(load_config(cfg, overrides), tmp_path / "first", progress=False)
    meta = json.loads((tmp_path / "first" / "run.json").read_text())
    # everything needed to run it again is in run.json: the config as given, the overrides ...
    assert meta["overrides"] == overrides and "seed = 11" in meta["config_given"]
    resolved = meta["config_resolved"]
    assert resolved["goal_sets"][0]["seed"] == 41 and [s["seed"] for s in resolved["starts"]] == [
        -1,
        0,
        1,
    ]
    assert {s["label"]: s["settings"]["max_iter"] for s in resolved["solvers"]} == dict.fromkeys(
        ["ipopt", "dls", "zhao-badler", "nlopt-slsqp", "sqp-gauss-newton"], 1000
    )
    assert {"nlpik", "casadi", "nlopt", "numpy"} <= set(meta["versions"]) and meta["command"]
    # ... so a rerun from run.json alone (the config file moved away) gives the same tables
    cfg.unlink()
    again = run_experiment(
        load_config(meta["config_path"], meta["overrides"], text=meta["config_given"]),
        tmp_path / "again",
        progress=False,
    )
    assert len(first.results) == 3 * 3 * 5
    pd.testing.assert_frame_equal(comparable(first.results), comparable(again.results))
    h1 = pd.read_parquet(tmp_path / "first" / "history.parquet")
    h2 = pd.read_parquet(tmp_path / "again" / "history.parquet")
    pd.testing.assert_frame_equal(comparable(h1), comparable(h2))
    # and the seeds matter: another target seed gives other targets
    other = run_experiment(
        load_config(
            meta["config_path"],
            ["goal_sets.0.seed=42", "experiment.time_limit=30"],
            text=meta["config_given"],
        ),
        tmp_path / "other",
        progress=False,
    )
    assert not comparable(other.results)["q"].equals(comparable(first.results)["q"])
