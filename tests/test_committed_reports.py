"""Every committed report is checkable against the data committed beside it.

Each README under reports/ must say the command and the commit that produced it and have its data
(results.parquet, run.json) beside it or in the directory it names; its headline numbers —
success counts and rates, Wilson intervals, medians, shifted geometric means, scaling slopes — are
recomputed here from that data with pandas, numpy and scipy (not with nlpik's report code), and
the test fails when a README drifts from its data.  The studies' own READMEs under experiments/
that quote headline tables are held to the same data.

A study whose report predates committed data is listed in PENDING until it is rerun
(``make studies``); a listed report that has data fails, so the list only shrinks.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.stats import binomtest

ROOT = Path(__file__).resolve().parents[1]
REPORTS = ROOT / "reports"
#: Reports not yet rerun with their data committed (the rerun of every study removes them).
PENDING: set[str] = set()


def report_dirs() -> list[Path]:
    return sorted(p.parent for p in REPORTS.rglob("README.md"))


def rel(d: Path) -> str:
    return str(d.relative_to(REPORTS))


CHECKED = [d for d in report_dirs() if rel(d) not in PENDING]


# ---- reading -------------------------------------------------------------------------------------
def data_dir(d: Path) -> Path:
    """Where a report's data lies: beside it, or the directory its provenance line names."""
    text = (d / "README.md").read_text()
    m = re.search(r"The data it was made from is in `([^`]+)` \(relative to this report\)", text)
    return (d / m.group(1)).resolve() if m else d


def results_of(d: Path) -> pd.DataFrame:
    return pd.read_parquet(data_dir(d) / "results.parquet")


def tables(text: str) -> list[tuple[str, list[str], list[list[str]]]]:
    """(the heading above, header cells, row cells) of every Markdown table."""
    out, heading, lines = [], "", text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("#"):
            heading = line.lstrip("#").strip()
        if (
            line.startswith("|")
            and i + 1 < len(lines)
            and re.match(r"^\|[-:|\s]+\|$", lines[i + 1])
        ):
            head = [c.strip() for c in line.strip("|").split("|")]
            rows = []
            i += 2
            while i < len(lines) and lines[i].startswith("|"):
                rows.append([c.strip() for c in re.split(r"(?<!\\)\|", lines[i].strip("|"))])
                i += 1
            out.append((heading, head, rows))
            continue
        i += 1
    return out


def num(cell: str) -> float:
    cell = cell.replace("*", "").strip()
    return float("nan") if cell in ("–", "-", "") else float(cell)


def close(shown: str, value: float, digits: int = 3) -> bool:
    """Whether ``shown`` is ``value`` to the precision it is written with (``digits``
    significant)."""
    x = num(shown)
    if np.isnan(x) or np.isnan(value):
        return np.isnan(x) and np.isnan(value)
    return abs(x - value) <= max(abs(value) * 0.6 * 10 ** (1 - digits), 1e-12)


def wilson(k: int, n: int) -> tuple[float, float]:
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    return ci.low, ci.high


def interval(cell: str) -> tuple[float, float]:
    lo, hi = re.match(r"\[([\d.]+), ([\d.]+)\]", cell.replace("*", "")).groups()
    return float(lo) / 100, float(hi) / 100


# ---- every report has its data and says where it came from ---------------------------------------
#: Files that count as a report's raw data.
DATA_SUFFIXES = (".parquet", ".csv", ".json")


@pytest.mark.parametrize("d", report_dirs(), ids=rel)
def test_a_report_says_its_command_and_commit_and_has_its_data(d):
    text = (d / "README.md").read_text()
    has_data = any(p.suffix in DATA_SUFFIXES for p in data_dir(d).iterdir())
    if rel(d) in PENDING:
        assert not (data_dir(d) / "results.parquet").exists(), (
            f"{rel(d)} has its data now: remove it from PENDING so it is checked"
        )
        pytest.skip(f"{rel(d)}: study not yet rerun with its data committed (make study-...)")
    assert re.search(r"(Produced by|Command:) `[^`]+`", text), "no command"
    assert re.search(r"(commit `|git )[0-9a-f]{7,}", text), "no commit"
    assert has_data, "no data beside the report"
    if not (data_dir(d) / "results.parquet").exists():
        return  # a study with its own data files (CSV): its own test recomputes it
    assert (data_dir(d) / "run.json").exists()
    meta = json.loads((data_dir(d) / "run.json").read_text())
    commit = re.search(r"at commit `([0-9a-f]+)`", text).group(1)
    assert str(meta["git_commit"]).startswith(commit)
    assert meta.get("command") and f"`{meta['command']}`" in text
    if "with uncommitted changes" not in text:
        assert not meta.get("git_dirty")


# ---- standard reports (nlpik report) -------------------------------------------------------------
def standard(d: Path) -> bool:
    return (d / "README.md").read_text().splitlines()[0].endswith("— nlpik benchmark report")


def group_of(res: pd.DataFrame) -> pd.Series:
    several = res.groupby("figure")["goal_set"].transform("nunique") > 1
    return res["figure"].where(~several, res["figure"] + "/" + res["goal_set"])


def time_limit(settings: str) -> float:
    v = json.loads(settings).get("time_limit")
    return float(v) if v else np.nan


def stated_rule(text: str, res: pd.DataFrame) -> tuple[float, float | None]:
    """(shift [s], penalty [s] or None for each failure at its own time limit) as the report states
    them; a shift chosen by the study's rule is recomputed from the data and checked."""
    if m := re.search(r"the study's shift of ([\d.]+) (µs|ms)", text):
        shown = float(m.group(1)) * (1e-6 if m.group(2) == "µs" else 1e-3)
        ok = res["success"].to_numpy(bool)
        t = res["solve_time"].to_numpy(float)
        timed = np.isfinite(t) & (t > 0)
        t = t[ok & timed] if (ok & timed).any() else t[timed]  # none succeeded: every time
        shift = 0.01 * float(np.quantile(t, 0.1))
        assert close(m.group(1), shift / (1e-6 if m.group(2) == "µs" else 1e-3)), (shown, shift)
    else:
        shift = float(re.search(r"shift of ([\d.]+) ms", text).group(1)) / 1e3
    if m := re.search(r"counts at one penalty, the study's time limit \(([\d.]+) s\)", text):
        return shift, float(m.group(1))
    if m := re.search(r"counts at the penalty ([\d.]+) s", text):
        return shift, float(m.group(1))
    return shift, None


@pytest.mark.parametrize("d", [d for d in CHECKED if standard(d)], ids=rel)
def test_standard_report_tables_are_recomputed_from_the_data(d):
    text = (d / "README.md").read_text()
    res = results_of(d)
    res = res[res["status"] != "refused"].assign(group=lambda r: group_of(r))
    shift, penalty = stated_rule(text, res)
    checked = 0
    for heading, head, rows in tables(text):
        if heading == "Per solver":
            keys = ["solver_label"]
        elif heading.startswith("Per solver and figure"):
            keys = ["group", "solver_label"]
        else:
            continue
        col = {h: i for i, h in enumerate(head)}
        assert len(rows) == res.groupby(keys).ngroups
        for row in rows:
            key = tuple(row[: len(keys)])
            g = res[np.logical_and.reduce([res[k] == v for k, v in zip(keys, key, strict=True)])]
            k, n = int(g["success"].sum()), len(g)
            assert int(row[col["solves"]]) == n, (key, row)
            assert row[col["success [%]"]] == f"{100 * k / n:.1f}", (key, row)
            lo, hi = interval(row[col["95 % CI [%]"]])
            if "problems" in col:  # repetitions: the interval is over distinct problems
                per = g.groupby(["figure", "goal_set", "target", "start", "start_seed"])["success"]
                assert int(row[col["problems"]]) == per.ngroups, (key, row)
                k, n = round(float(per.mean().sum())), per.ngroups  # deterministic repeats
            assert (lo, hi) == pytest.approx(wilson(k, n), abs=0.00051), (key, row)
            assert close(row[col["median time [ms]"]], 1e3 * g["solve_time"].median()), (key, row)
            assert close(row[col["median iterations"]], g["iterations"].median()), (key, row)
            t = g["solve_time"].to_numpy(float)
            failed = ~g["success"].to_numpy(bool)
            if penalty is None:  # reports before the study rule: failures at their own limit
                tl = g["settings"].map(time_limit).to_numpy(float)
                t = np.where(failed & np.isfinite(tl), np.fmax(t, tl), t)
            else:  # one penalty; a problem's time is the median over its repetitions
                t = np.where(failed, penalty, t)
                problem = ["figure", "goal_set", "target", "start", "start_seed"]
                t = g.assign(_t=t).groupby(problem)["_t"].median().to_numpy(float)
            t = t[np.isfinite(t)]
            shgeom = np.exp(np.mean(np.log(t + shift))) - shift
            assert close(row[col["shifted geom. mean [ms]"]], 1e3 * shgeom), (key, row)
            checked += 1
    assert checked >= res["solver_label"].nunique()


def chain_slopes(res: pd.DataFrame) -> dict[str, float]:
    """Per solver label: the slope of log(median successful time) on log(dof) along chain-N."""
    ok = res[res["success"] & res["figure"].str.fullmatch(r"chain-\d+")]
    out = {}
    for label, g in ok.groupby("solver_label"):
        med = g.groupby("dof")["solve_time"].median()
        med = med[med > 0]
        if len(med) >= 2:
            out[label] = float(
                np.polyfit(np.log(med.index.to_numpy(float)), np.log(med.to_numpy()), 1)[0]
            )
    return out


@pytest.mark.parametrize("d", [d for d in CHECKED if standard(d)], ids=rel)
def test_scaling_slopes_in_a_report_are_the_slopes_of_its_data(d):
    text = (d / "README.md").read_text()
    label = r"[\w\-\[\]=.,']+(?: \([\w ]+\))?"  # a solver label, maybe with a note: "x (one start)"
    shown = dict(re.findall(rf"({label})(?: on chain-N)?: t ∝ dof\^(-?\d+(?:\.\d+)?)", text))
    if not shown:
        pytest.skip("no scaling fit in this report")
    expected = chain_slopes(results_of(d))
    assert set(shown) == set(expected)
    for label, k in shown.items():
        assert float(k) == pytest.approx(expected[label], abs=0.0051), label


# ---- the studies with their own READMEs ----------------------------------------------------------
def _dm_summary(df: pd.DataFrame) -> pd.DataFrame:
    s = df[df["step"] >= 1].groupby(["path", "solver", "mode"], sort=False)
    return pd.DataFrame(
        {
            "steps": s.size(),
            "solved": s["success"].sum(),
            "iters": s["iterations"].median(),
            "time": s["solve_time"].median(),
            "p90": s["solve_time"].quantile(0.9),
            "max_jump": s["jump"].max(),
            "small": s["jump"].apply(lambda j: int((j > 0.1).sum())),
            "big": s["jump"].apply(lambda j: int((j > 0.5).sum())),
        }
    )


@pytest.mark.skipif("direct_manipulation" in PENDING, reason="not rerun yet")
def test_direct_manipulation_readmes_are_its_data():
    d = REPORTS / "direct_manipulation"
    s = _dm_summary(results_of(d))
    ((_, head, rows),) = [
        t for t in tables((d / "README.md").read_text()) if t[0].startswith("Medians per path")
    ]
    col = {h: i for i, h in enumerate(head)}
    assert len(rows) == len(s)
    for row in rows:
        r = s.loc[(row[col["path"]], row[col["solver"]], row[col["start"]])]
        assert row[col["solved"]] == f"{int(r.solved)}/{int(r.steps)}"
        assert close(row[col["median iterations"]], r.iters) and close(
            row[col["median time [ms]"]], 1e3 * r.time
        )
        assert close(row[col["p90 time [ms]"]], 1e3 * r.p90) and close(
            row[col["max jump [rad]"]], r.max_jump
        )
        assert row[col["jumps > 0.1 / 0.5 rad"]] == f"{int(r.small)} / {int(r.big)}"
    study = (ROOT / "experiments" / "direct_manipulation" / "README.md").read_text()
    ((_, head, rows),) = [t for t in tables(study) if "iterations" in t[1] and "back end" in t[1]]
    col = {h: i for i, h in enumerate(head)}
    for row in rows:
        warm, cold = (
            s.loc[(row[col["path"]], row[col["back end"]], "warm")],
            s.loc[(row[col["path"]], row[col["back end"]], "cold")],
        )
        w, c = (x.strip() for x in row[col["iterations"]].split("/"))
        assert close(w, warm.iters) and close(c, cold.iters), row
        w, c = (x.strip() for x in row[col["time [ms]"]].split("/"))
        assert close(w, 1e3 * warm.time) and close(c, 1e3 * cold.time), row
        assert row[col["solved"]] == f"{int(warm.solved)} / {int(cold.solved)}", row
        w, c = (x.strip() for x in row[col["max jump [rad]"]].split("/"))
        assert close(w, warm.max_jump, 2) and close(c, cold.max_jump, 2), row


def _arm_summary(res: pd.DataFrame) -> pd.DataFrame:
    g = res.groupby("solver_label")
    t = g["solve_time"]
    return pd.DataFrame(
        {
            "n": g.size(),
            "k": g["success"].sum(),
            "median": t.median(),
            "p90": t.quantile(0.9),
            "mean": t.mean(),
            "max": t.max(),
        }
    )


@pytest.mark.skipif("arm_protocol" in PENDING, reason="not rerun yet")
def test_arm_protocol_readmes_are_its_data():
    d = REPORTS / "arm_protocol"
    s = _arm_summary(results_of(d))
    ((_, head, rows),) = [t for t in tables((d / "README.md").read_text()) if t[0] == "Results"]
    col = {h: i for i, h in enumerate(head)}
    assert len(rows) == len(s)
    for row in rows:
        r = s.loc[row[col["back end"]]]
        assert row[col["solved"]] == f"{int(r.k)}/{int(r.n)}"
        assert interval(row[col["95 % CI [%]"]]) == pytest.approx(
            wilson(int(r.k), int(r.n)), abs=0.00051
        )
        for c, v in (
            ("median [ms]", r["median"]),
            ("p90 [ms]", r.p90),
            ("mean [ms]", r["mean"]),
            ("max [ms]", r["max"]),
        ):
            assert close(row[col[c]], 1e3 * v), (row, c)
    study = (ROOT / "experiments" / "arm_protocol" / "README.md").read_text()
    ((_, head, rows),) = [
        t for t in tables(study) if t[1][0] == "back end" and "5 ms, restarts" in t[1]
    ]
    columns = {
        "5 ms, restarts": "restarts-{}",
        "5 ms, single shot from rest": "{}",
        "50 ms, restarts": "restarts-{}-50ms",
    }
    for row in rows:
        for c, pattern in columns.items():
            cell = row[head.index(c)]
            if cell in ("–", "-"):
                continue
            r = s.loc[pattern.format(row[0])]
            m = re.match(r"\**(\d+)/(\d+)\**, ([\d.]+) / ([\d.]+) / ([\d.]+)", cell)
            assert m, cell
            assert (int(m.group(1)), int(m.group(2))) == (int(r.k), int(r.n)), (row[0], c)
            for shown, v in zip(m.groups()[2:], (r["median"], r.p90, r["mean"]), strict=True):
                assert close(shown, 1e3 * v), (row[0], c, shown, v)


@pytest.mark.skipif("constraints" in PENDING, reason="not rerun yet")
def test_constraints_readme_is_its_data():
    d = REPORTS / "constraints"
    res = results_of(d)
    ((_, head, rows),) = [
        t
        for t in tables((d / "README.md").read_text())
        if t[0].startswith("Violations per back end")
    ]
    col = {h: i for i, h in enumerate(head)}
    assert len(rows) == res["solver_label"].nunique()
    for row in rows:
        g = res[res["solver_label"] == row[col["back end"]]]
        ran = g[g["status"] != "refused"]
        reachable = ran[~ran["goal_set"].str.contains("beyond")]
        assert row[col["refused"]].split(" ")[0] == f"{len(g) - len(ran)}/{len(g)}", row
        assert (
            row[col["solved (reachable sets)"]]
            == f"{int(reachable['success'].sum())}/{len(reachable)}"
        ), row
        assert close(row[col["max viol_bounds"]], ran["viol_bounds"].max(), 2) or (
            row[col["max viol_bounds"]] == "0" and ran["viol_bounds"].max() == 0
        ), row


def test_whole_body_readme_is_its_data():
    """The plausible-pose table, the success check and the time table of the whole-body study,
    recomputed from results.parquet and geometry.parquet with pandas alone."""
    d = REPORTS / "whole_body"
    text = (d / "README.md").read_text()
    res = results_of(d).merge(pd.read_parquet(d / "geometry.parquet"), on="case_id", how="left")
    ran = res[res["status"] != "refused"].copy()
    ran["plausible"] = (
        (ran["hand_error"] <= 1e-3)
        & (ran["feet_position_error"] <= 1e-3)
        & (ran["feet_orientation_error"] <= 1e-2)
        & (ran["com_margin"] >= 0.02 - 1e-6)
        & (ran["min_distance_reach_pairs"] >= -1e-6)
    )
    ((_, head, rows),) = [t for t in tables(text) if t[0].startswith("Plausible poses")]
    col = {h: i for i, h in enumerate(head)}
    assert len(rows) == res.groupby(["goal_set", "solver_label"]).ngroups
    for row in rows:
        g = ran[(ran["goal_set"] == row[0]) & (ran["solver_label"] == row[1])]
        if row[col["plausible"]] == "refused":
            assert not len(g), row
            continue
        assert row[col["plausible"]] == f"{int(g['plausible'].sum())}/{len(g)}", row
        assert row[col["judged success"]] == f"{int(g['success'].sum())}/{len(g)}", row
        assert close(row[col["median time [ms]"]], 1e3 * g["solve_time"].median()), row
    ((_, head, rows),) = [t for t in tables(text) if t[0].startswith("Without and with")]
    for row in rows:
        g = ran[ran["goal_set"].str.startswith(row[0].removesuffix("-*") + "-")]
        ok = g[g["success"]]
        shown = [int(x) for x in row[1:]]
        assert shown[:3] == [len(g), len(ok), int(g["plausible"].sum())], row
        assert shown[3] == int((ok["min_distance_reach_pairs"] < -1e-6).sum()), row
        assert shown[4] == int((ok["com_margin"] < 0.02 - 1e-6).sum()), row
    wb = ran[ran["goal_set"].str.startswith("wb") & ran["success"]]
    bad = int(((wb["min_distance_reach_pairs"] < -1e-6) | (wb["com_margin"] < 0.02 - 1e-6)).sum())
    assert f"by more than 1e-6 m: **{bad}**" in text
    assert bad == 0  # the study's target: no constrained success penetrates or leaves the support
    wbr = ran[ran["goal_set"].str.startswith("wb")].copy()
    wbr["variant"] = wbr["goal_set"].str.rsplit("-", n=1).str[0]
    med = wbr.groupby(["variant", "solver_label"])["solve_time"].median().sort_values()
    (variant, best), fastest = med.index[0], med.iloc[0]
    assert f"**{best}** on `{variant}-*`, median {1e3 * fastest:.3g} ms over its" in text
