"""Summaries of a run's results: per solver × figure (× goal set where a figure has several) success
rate, solve times, iterations, statuses, and the refused cases apart.

Used at the end of ``nlpik run`` and by ``nlpik show RUN_DIR``.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from nlpik.errors import NlpikError
from nlpik.experiments.problems import with_groups


class RunDirError(NlpikError, ValueError):
    """A directory holds no run results."""


#: The result columns :func:`summarize` and :func:`status_counts` read.
SUMMARY_COLUMNS = (
    "case_id",
    "figure",
    "goal_set",
    "solver_label",
    "status",
    "success",
    "solve_time",
    "iterations",
)


def read_results(run_dir: str | Path, columns=None) -> tuple[pd.DataFrame, bool]:
    """(results, complete): results.parquet, or the parts of a run still going or interrupted;
    only ``columns`` when given (a million rows' summary reads what it needs)."""
    run_dir = Path(run_dir)
    final = run_dir / "results.parquet"
    columns = list(columns) if columns is not None else None
    if final.exists():
        return pd.read_parquet(final, columns=columns), True
    parts = (
        sorted((run_dir / "parts").glob("results-*.parquet"))
        if (run_dir / "parts").is_dir()
        else []
    )
    if not parts:
        what = (
            "does not exist"
            if not run_dir.exists()
            else "holds no results.parquet or parts/results-*.parquet"
        )
        raise RunDirError(f"{run_dir}: {what} (is it a run directory from 'nlpik run'?)")
    df = pd.concat([pd.read_parquet(p, columns=columns) for p in parts], ignore_index=True)
    return df.drop_duplicates("case_id", keep="last").sort_values(
        "case_id", ignore_index=True
    ), False


def summarize(results: pd.DataFrame) -> pd.DataFrame:
    """One row per (solver_label, group): cases run, success rate, median/p90 solve time [s], median
    iterations (over the cases that ran), and ``refused`` (cases not run: the back end does not take
    the problem).  A group is the figure, or figure/goal set where a figure has several goal sets
    (:func:`~nlpik.experiments.problems.group_labels`), so those are never pooled."""
    results = with_groups(results)
    ran = results[results["status"] != "refused"]
    g = ran.groupby(["solver_label", "group"], sort=False)
    out = pd.DataFrame(
        {
            "cases": g.size(),
            "success_rate": g["success"].mean(),
            "median_time": g["solve_time"].median(),
            "p90_time": g["solve_time"].quantile(0.9),
            "median_iterations": g["iterations"].median(),
        }
    )
    refused = (
        results[results["status"] == "refused"]
        .groupby(["solver_label", "group"], sort=False)
        .size()
    )
    out = out.join(refused.rename("refused"), how="outer")
    out["cases"] = out["cases"].fillna(0).astype(int)
    out["refused"] = out["refused"].fillna(0).astype(int)
    return out.reset_index().sort_values(
        ["group", "solver_label"], kind="stable", ignore_index=True
    )


#: Status columns in the order ``nlpik show`` prints them (others follow).
STATUS_ORDER = (
    "success",
    "local_minimum",
    "max_iter",
    "time_limit",
    "infeasible",
    "error",
    "timeout",
)


def status_counts(results: pd.DataFrame) -> pd.DataFrame:
    """Cases per (solver_label, group) and status, statuses as columns."""
    results = with_groups(results)
    counts = (
        results.groupby(["solver_label", "group", "status"], sort=False)
        .size()
        .unstack(fill_value=0)
    )
    cols = [c for c in STATUS_ORDER if c in counts.columns] + sorted(
        c for c in counts.columns if c not in STATUS_ORDER
    )
    return counts[cols].reset_index()


def _ms(seconds: float) -> str:
    if pd.isna(seconds):
        return "-"
    ms = seconds * 1e3
    return f"{ms:.3g}" if ms < 1000 else f"{ms:.0f}"


def summary_table(results: pd.DataFrame, statuses: bool = False, title: str | None = None):
    """A rich Table of :func:`summarize` (and, with ``statuses``, the status counts)."""
    from rich.markup import escape
    from rich.table import Table

    s = summarize(results)
    counts = status_counts(results) if statuses else None
    status_cols = (
        [c for c in counts.columns if c not in ("solver_label", "group", "refused")]
        if statuses
        else []
    )
    several = (with_groups(results)["group"] != results["figure"].astype(str)).any()
    refused = bool(s["refused"].any())
    table = Table(title=escape(title) if title else None)
    for col, justify in (
        ("solver", "left"),
        ("figure/goal set" if several else "figure", "left"),
        ("cases", "right"),
        ("success rate", "right"),
        ("median ms", "right"),
        ("p90 ms", "right"),
        ("median iter", "right"),
    ):
        table.add_column(col, justify=justify)
    for col in status_cols:
        table.add_column(f"n {col}", justify="right")
    if refused:
        table.add_column("refused (not run)", justify="right")
    for _, r in s.iterrows():
        rate = "-" if pd.isna(r.success_rate) else f"{100 * r.success_rate:.0f}%"
        cells = [
            escape(r.solver_label),
            escape(r.group),
            str(r.cases),
            rate,
            _ms(r.median_time),
            _ms(r.p90_time),
            "-" if pd.isna(r.median_iterations) else f"{r.median_iterations:g}",
        ]
        if statuses:
            row = counts[(counts.solver_label == r.solver_label) & (counts.group == r.group)].iloc[
                0
            ]
            cells += [str(int(row[c])) for c in status_cols]
        if refused:
            cells.append(str(int(r.refused)))
        table.add_row(*cells)
    return table
