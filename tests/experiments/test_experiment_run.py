"""``nlpik run`` end to end (serial, chain-3, two back ends): the tables follow
docs/results-schema.md, ``success`` agrees with an FK recomputed here independently, run.json
records versions and machine, ``--dry-run`` runs nothing, ``nlpik show`` summarizes."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from experiment_helpers import chain3_config
from scipy.spatial.transform import Rotation

from nlpik.cli import main
from nlpik.figure.io import load_figure
from nlpik.goals import random_reachable_goals

SCHEMA_DOC = Path(__file__).resolve().parents[2] / "docs" / "results-schema.md"


def doc_columns(section: str) -> list[str]:
    """Column names listed in a table of docs/results-schema.md (first cell of each row)."""
    text = SCHEMA_DOC.read_text().split(f"## {section}", 1)[1].split("\n## ", 1)[0]
    cols = []
    for line in text.splitlines():
        m = re.match(r"^\|\s*([a-z_, ]+?)\s*\|", line)
        if m and m.group(1) not in ("column",):
            cols += [c.strip() for c in m.group(1).split(",")]
    return cols


def chain3_tip(q: np.ndarray, n: int = 3, length: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Tip (position, rotation) of chain-n written out here: joint i at length/n along the previous
    link's x, turning about z, y, z, ...; the tip a further length/n along x."""
    step = length / n
    R, p = np.eye(3), np.zeros(3)
    for i, angle in enumerate(q):
        if i:
            p = p + R @ np.array([step, 0.0, 0.0])
        axis = np.array([0.0, 0.0, 1.0]) if i % 2 == 0 else np.array([0.0, 1.0, 0.0])
        R = R @ Rotation.from_rotvec(axis * angle).as_matrix()
    return p + R @ np.array([step, 0.0, 0.0]), R


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("run")
    cfg = chain3_config(tmp, targets=4)
    out = tmp / "out"
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 0
    return cfg, out


def test_tables_follow_the_schema_doc(run_dir):
    _, out = run_dir
    res, hist = pd.read_parquet(out / "results.parquet"), pd.read_parquet(out / "history.parquet")
    assert list(res.columns) == doc_columns("results.parquet")
    assert list(hist.columns) == doc_columns("history.parquet")
    assert len(res) == 4 * 3  # 4 targets x (ipopt max_iter 3 and 100, ipopt-lbfgs)
    assert list(res.case_index) == list(range(len(res)))  # in expansion order
    assert set(res.solver_label) == {"ipopt[max_iter=3]", "ipopt[max_iter=100]", "ipopt-lbfgs"}
    assert (res.dof == 3).all() and (res.n_goals == 1).all() and (res.worker == "serial").all()
    assert res.build_time.gt(0).sum() == 1  # built once, reported on the case that built it
    assert set(hist.case_id) <= set(res.case_id) and len(hist) >= len(res)
    its = hist.groupby("case_id").iteration.max()
    assert (
        its.loc[res.set_index("case_id").index] <= res.set_index("case_id").iterations + 1
    ).all()
    cases = pd.read_parquet(out / "cases.parquet")
    assert list(cases.case_id) == list(res.case_id) and list(cases.case_index) == list(
        res.case_index
    )
    assert (cases.settings.astype(str) == res.settings).all()


def test_success_agrees_with_independent_fk(run_dir):
    _, out = run_dir
    res = pd.read_parquet(out / "results.parquet")
    fig = load_figure("chain-3")
    for row in res.itertuples():
        goals, q_true = random_reachable_goals(fig, ["pose:tip"], row.target_seed)
        goal = goals[0]
        p_true, _ = chain3_tip(q_true)
        assert np.allclose(p_true, goal.target, atol=1e-12)  # the FK written here is right
        p, R = chain3_tip(np.asarray(row.q))
        pos_err = np.linalg.norm(p - np.asarray(goal.target))
        R_goal = np.column_stack([goal.x_axis, goal.y_axis, np.cross(goal.x_axis, goal.y_axis)])
        ang_err = Rotation.from_matrix(R_goal.T @ R).magnitude()
        within = np.all(np.asarray(row.q) >= fig.lower - 1e-6) and np.all(
            np.asarray(row.q) <= fig.upper + 1e-6
        )
        assert row.success == bool(pos_err <= 1e-3 and ang_err <= 1e-2 and within), row.case_id
        assert abs(row.err_position - pos_err) < 1e-9
    assert res.success.any() and not res.success.all()  # max_iter=3 cannot get there
    assert not res[res.solver_label == "ipopt[max_iter=3]"].success.any()


def test_run_json_records_versions_and_machine(run_dir):
    cfg, out = run_dir
    meta = json.loads((out / "run.json").read_text())
    for key in ("nlpik", "casadi", "nlopt", "numpy", "python", "pyarrow"):
        assert meta["versions"][key], key
    assert meta["machine"]["cpu"] and meta["machine"]["nproc"] >= 1 and meta["machine"]["platform"]
    assert meta["config_given"] == Path(cfg).read_text()
    assert meta["config_resolved"]["solvers"][0]["label"] == "ipopt[max_iter=3]"
    assert meta["n_cases"] == meta["n_done"] == 12
    assert meta["executor"] == "serial" and meta["workers"] == 1
    assert meta["started"] <= meta["finished"]
    assert meta["git_commit"] is None or re.fullmatch(r"[0-9a-f]{40}", meta["git_commit"])


def test_show_prints_the_summary(run_dir, capsys):
    _, out = run_dir
    capsys.readouterr()
    assert main(["show", str(out)]) == 0
    text = capsys.readouterr().out
    res = pd.read_parquet(out / "results.parquet")
    for label, group in res.groupby("solver_label"):
        line = next(ln for ln in text.splitlines() if f" {label} " in ln)
        assert "chain-3" in line and f"{100 * group.success.mean():.0f}%" in line
        assert f" {int(group.success.sum())} " in line  # the success count column
    assert "n success" in text and "12/12 cases" in text


def test_rerun_keeps_a_finished_run_and_refuses_an_unfinished_one(tmp_path, capsys):
    cfg = chain3_config(tmp_path, '[[solvers]]\nname = "ipopt"\n', targets=2)
    out = tmp_path / "out"
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 0
    first = pd.read_parquet(out / "results.parquet")
    capsys.readouterr()
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 0
    assert "held a finished run; moved it to" in capsys.readouterr().err
    aside = [p for p in tmp_path.iterdir() if p.name.startswith("out.")]
    assert len(aside) == 1
    pd.testing.assert_frame_equal(first, pd.read_parquet(aside[0] / "results.parquet"))
    meta = json.loads((out / "run.json").read_text())
    meta["finished"] = None  # as if interrupted
    (out / "run.json").write_text(json.dumps(meta))
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 2
    assert (
        "holds an unfinished run (2 cases done); continue it with --resume"
        in capsys.readouterr().err
    )
    assert main(["run", "--resume", "--out", str(tmp_path / "nothing"), "--quiet"]) == 2
    assert "no run to resume" in capsys.readouterr().err
    # a run that never finished a case (say, no scheduler answered) is simply started again
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "cases.json").write_text("[]")
    assert main(["run", str(cfg), "--out", str(empty), "--quiet"]) == 0
    assert len(pd.read_parquet(empty / "results.parquet")) == 2


def test_dry_run_lists_cases_and_runs_nothing(tmp_path, capsys):
    cfg = chain3_config(tmp_path, targets=2)
    out = tmp_path / "never"
    assert (
        main(["run", str(cfg), "--out", str(out), "--dry-run", "--set", "goal_sets.0.targets=5"])
        == 0
    )
    text = capsys.readouterr().out
    assert "15 cases" in text and "chain-3/tip/t4/rest/ipopt-lbfgs/r0" in text
    assert re.search(r"chain-3\s*│\s*tip\s*│\s*ipopt\[max_iter=3\]\s*│\s*5", text)
    assert not out.exists()


def test_unknown_bundled_config_is_one_clear_line(tmp_path, capsys):
    assert main(["run", "quickstrat"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no such config file" in err[0] and "quickstart" in err[0]
