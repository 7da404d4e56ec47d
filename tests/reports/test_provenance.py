"""A report carries its data and says where it came from, so it can be checked and redrawn."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
from report_fixtures import synthetic_history, synthetic_results, write_run_dir

from nlpik.experiments.metadata import command_line
from nlpik.reports import write_report
from nlpik.reports.provenance import MAX_HISTORY_ROWS, history_subset, thin_history


def test_the_report_writes_its_data_and_redraws_the_same_tables_from_it(tmp_path):
    run = write_run_dir(tmp_path / "run")
    meta = json.loads((run / "run.json").read_text())
    (run / "run.json").write_text(
        json.dumps({**meta, "command": "nlpik run configs/synthetic.toml"})
    )
    out = write_report(run, tmp_path / "report", formats=("md",))
    saved = pd.read_parquet(out / "results.parquet")
    assert saved.case_id.tolist() == sorted(pd.read_parquet(run / "results.parquet").case_id)
    assert len(pd.read_parquet(out / "history.parquet")) == len(
        pd.read_parquet(run / "history.parquet")
    )
    assert json.loads((out / "run.json").read_text())["git_commit"] == meta["git_commit"]
    text = (out / "README.md").read_text()
    assert "Produced by `nlpik run configs/synthetic.toml` at commit `0123456789ab`" in text
    assert "beside this report: `results.parquet`" in text
    again = write_report(out, tmp_path / "again", formats=("md",))  # from the committed copy alone
    body = [
        line for line in text.splitlines() if not line.startswith(("Run directory", "Produced by"))
    ]
    redrawn = [
        line
        for line in (again / "README.md").read_text().splitlines()
        if not line.startswith(("Run directory", "Produced by"))
    ]
    assert body == redrawn


def test_no_data_writes_and_links_none(tmp_path):
    out = write_report(
        write_run_dir(tmp_path / "run"), tmp_path / "report", formats=("md",), data=False
    )
    assert (
        not (out / "results.parquet").exists()
        and "beside this report" not in (out / "README.md").read_text()
    )


def test_a_large_history_is_committed_as_a_documented_subset_the_plots_are_drawn_from():
    res = synthetic_results((7,), 6).assign(iterations=3000)
    hist = synthetic_history(res)
    assert len(hist) > MAX_HISTORY_ROWS
    thin, note = history_subset(hist)
    assert len(thin) < MAX_HISTORY_ROWS and f"{len(thin)} of its {len(hist)} rows" in note
    for cid, g in thin.groupby("case_id"):
        its = g.iteration.to_numpy()
        assert list(its[:21]) == list(range(21))  # every iteration up to 20
        assert its[-1] == hist[hist.case_id == cid].iteration.max()  # and the last
        ratios = its[21:] / its[20:-1]
        assert ratios.max() < 10 ** (1 / 20) * 1.6  # about 20 per decade beyond
    assert thin_history(thin).equals(thin)  # thinning a subset again keeps it


def test_the_command_line_is_what_a_user_types(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "experiments").mkdir()
    script = tmp_path / "experiments" / "run.py"
    assert command_line([str(script), "--steps", "20"]) == "python experiments/run.py --steps 20"
    assert command_line(["/usr/bin/nlpik", "run", "my config.toml"]) == "nlpik run 'my config.toml'"
    assert np.isscalar(command_line([]))
