"""End to end: ``nlpik run`` on a tiny config (one figure, so no scaling plot), then
``nlpik report`` on its run directory."""

from __future__ import annotations

import re

import pandas as pd

from nlpik.cli import main

TINY = """
[experiment]
name = "tiny-e2e"
time_limit = 2.0
tolerances = { position = 2e-3 }

[[figures]]
name = "chain-3"

[[goal_sets]]
name = "tip"
goals = ["position:tip"]
targets = 2
seed = 11

[[solvers]]
name = "ipopt"
settings = { max_iter = [2, 100] }

[[solvers]]
name = "dls"
"""


def test_run_then_report(tmp_path, capsys):
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(TINY)
    run, out = tmp_path / "run", tmp_path / "report"
    assert main(["run", str(cfg), "--out", str(run), "--quiet"]) == 0
    assert main(["report", str(run), "--out", str(out)]) == 0
    capsys.readouterr()
    res = pd.read_parquet(run / "results.parquet")
    assert len(res) == 2 * 3  # targets x solver labels
    md = (out / "README.md").read_text()
    html = (out / "report.html").read_text()
    refs = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    plots = {"success.png", "times.png", "profile.png", "convergence-chain-3.png"}
    assert plots | {"figure-chain-3.png"} == set(refs)  # the figure rendered (tests/viz check it)
    assert "the goals of" not in md  # they were regenerated from the config and drawn
    assert "No scaling with degrees of freedom plot: the run has a single DoF (3)" in md
    assert all(
        (out / r).stat().st_size > 1000 and (out / r).with_suffix(".svg").exists() for r in plots
    )
    assert html.count("data:image/png;base64,") == len(refs)
    # the tolerance the config set, and the status counts of the real results
    assert "| tip | 0.002 | 0.01 | 0.01 | 0.001 | 0.001 | 0.001 | 0.001 | 1e-06 | 0 |" in md
    counts = res.groupby("solver_label").status.value_counts().unstack(fill_value=0)
    header = next(line for line in md.splitlines() if line.startswith("| solver | success | "))
    names = [c.strip() for c in header.strip("|").split("|")][1:-1]
    for label, row in counts.iterrows():
        line = next(
            ln
            for ln in md.splitlines()
            if ln.startswith(f"| {label} |") and ln.endswith(f"| {row.sum()} |")
        )
        cells = [int(c) for c in line.strip("|").split("|")[1:-1]]
        assert cells == [int(row.get(n, 0)) for n in names]
