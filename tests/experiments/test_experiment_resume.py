"""A run killed with SIGKILL after some chunks, then resumed, gives the tables of an uninterrupted
run (timing and worker columns aside), without running a finished case twice."""

from __future__ import annotations

import json
import sys

import pandas as pd
from experiment_helpers import chain3_config, run_and_kill

from nlpik.cli import main
from nlpik.experiments.cases import expand
from nlpik.experiments.config import load_config
from nlpik.experiments.runner import run_experiment
from nlpik.experiments.store import ResultStore

SOLVERS = """
[[solvers]]
name = "ipopt"
settings = { max_iter = [5, 100] }
"""


def test_resume_after_sigkill_equals_a_clean_run(tmp_path):
    # enough cases that a loaded machine (a late poll) still finds the run unfinished
    # parts of 2 cases
    cfg = chain3_config(tmp_path, SOLVERS, targets=60, experiment="chunk_seconds = 60")
    total = 120
    out = tmp_path / "killed"
    run_and_kill(
        [sys.executable, "-m", "nlpik", "run", str(cfg), "--out", str(out), "--quiet"], out, 3
    )
    assert not (out / "results.parquet").exists()
    done_before = ResultStore(out).finished_ids()
    assert 6 <= len(done_before) < total
    meta = json.loads((out / "run.json").read_text())
    assert meta["finished"] is None

    assert main(["run", "--resume", "--out", str(out), "--quiet"]) == 0  # config from run.json
    meta = json.loads((out / "run.json").read_text())
    assert meta["n_done"] == total and meta["finished"] and len(meta["resumed"]) == 1
    resumed = pd.read_parquet(out / "results.parquet")
    assert len(resumed) == total and resumed.case_id.is_unique
    # finished cases were not run again: their rows came from the parts written before the kill
    parts = sorted((out / "parts").glob("results-*.parquet"))
    counts = pd.concat(
        [pd.read_parquet(p, columns=["case_id"]) for p in parts]
    ).case_id.value_counts()
    assert (counts == 1).all() and len(counts) == total

    clean = run_experiment(load_config(cfg), tmp_path / "clean", progress=False)
    from experiment_helpers import comparable

    pd.testing.assert_frame_equal(comparable(resumed), comparable(clean.results))
    hr = pd.read_parquet(out / "history.parquet")
    hc = pd.read_parquet(tmp_path / "clean" / "history.parquet")
    pd.testing.assert_frame_equal(comparable(hr), comparable(hc))


def test_resume_refuses_a_changed_config(tmp_path, capsys):
    cfg = chain3_config(tmp_path, SOLVERS, targets=2)
    out = tmp_path / "out"
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 0
    capsys.readouterr()
    assert (
        main(
            [
                "run",
                str(cfg),
                "--out",
                str(out),
                "--resume",
                "--quiet",
                "--set",
                "goal_sets.0.targets=3",
                "--set",
                "solvers.0.settings.tol=1e-6",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "does not match the run being resumed (2 cases added, 0 removed, 4 changed" in err
    # resuming a finished run with the same config runs nothing and keeps the tables
    before = pd.read_parquet(out / "results.parquet")
    assert main(["run", str(cfg), "--out", str(out), "--resume", "--quiet"]) == 0
    assert "0 cases run" in capsys.readouterr().out
    pd.testing.assert_frame_equal(before, pd.read_parquet(out / "results.parquet"))


def test_resume_where_the_finished_cases_are_not_a_prefix(tmp_path):
    """A process or Dask run killed mid-way leaves finished cases scattered (workers finish out of
    order), or a parts file goes missing: resume must run exactly the cases whose ids it did not
    find, not the first len(finished) of the expansion."""
    # 10 cases, parts of 2
    cfg = chain3_config(tmp_path, SOLVERS, targets=5, experiment="chunk_seconds = 60")
    clean = run_experiment(load_config(cfg), tmp_path / "clean", progress=False).results
    out = tmp_path / "holes"
    run_experiment(load_config(cfg), out, progress=False)
    parts = sorted((out / "parts").glob("results-*.parquet"))
    assert len(parts) == 5
    lost = set()
    for k in (0, 2):  # the first part and one in the middle: what is left is no prefix of the cases
        lost |= set(pd.read_parquet(out / "parts" / f"results-{k}.parquet").case_id)
        (out / "parts" / f"results-{k}.parquet").unlink()
        (out / "parts" / f"history-{k}.parquet").unlink()
    for name in ("results.parquet", "history.parquet"):
        (out / name).unlink()
    meta = json.loads((out / "run.json").read_text())
    (out / "run.json").write_text(json.dumps({**meta, "finished": None}))
    kept = ResultStore(out).finished_ids()
    order = [c.case_id for c in expand(load_config(cfg))]  # the order cases are run in
    assert len(lost) == 4 and not kept & lost and set(order[: len(kept)]) != kept

    outcome = run_experiment(load_config(cfg), out, resume=True, progress=False)
    assert outcome.n_run == len(lost)  # exactly the missing ones ran
    resumed = pd.read_parquet(out / "results.parquet")
    assert resumed.case_id.tolist() == order == clean.case_id.tolist()  # in expansion order
    assert resumed.case_index.tolist() == list(range(len(order)))
    rows = pd.concat(
        [pd.read_parquet(p, columns=["case_id"]) for p in (out / "parts").glob("results-*.parquet")]
    )
    assert rows.case_id.value_counts().max() == 1 and set(rows.case_id) == set(clean.case_id)
    from experiment_helpers import comparable

    pd.testing.assert_frame_equal(comparable(resumed), comparable(clean))
