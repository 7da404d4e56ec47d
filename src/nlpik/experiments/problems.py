"""What "a problem" is in a run's results, and the groups summaries are tabulated by.

A *problem* is a case without its solver: every case key
(:data:`~nlpik.experiments.columns.CASE_KEYS`)
that does not name the solver — figure, goal set, target (and its seed), start (and its seed),
repetition.  Every per-problem table (performance profiles, "best over back ends" comparisons)
is built from :func:`problem_keys`, so two random starts of one target are two problems, never
merged.  Repetitions of one case are not independent trials (a deterministic solve repeated gives
the same answer): success intervals and per-problem times count *distinct* problems
(:data:`DISTINCT_KEYS`, the problem keys without the repetition), and a problem's repetitions
only sharpen its time (their median).

A *group* is what a summary row or a plot panel pools over targets and starts: the figure, or the
figure and goal set (``figure/goal_set``) wherever more than one goal set applies to a figure
(soft and hard versions of one task must not be pooled).
"""

from __future__ import annotations

import pandas as pd

from nlpik.experiments.columns import CASE_KEYS

#: Case keys that name the solver (and the case itself); every other case key names the problem.
SOLVER_KEYS = ("case_id", "solver", "solver_label", "settings", "case_index")
#: Case keys that identify a problem, in case-key order.
PROBLEM_KEYS = tuple(c.name for c in CASE_KEYS if c.name not in SOLVER_KEYS)
#: Problem keys that tell distinct problems apart: all but the repetition.
DISTINCT_KEYS = tuple(k for k in PROBLEM_KEYS if k != "repetition")


def problem_keys(results: pd.DataFrame) -> list[str]:
    """The :data:`PROBLEM_KEYS` present in ``results`` (a table may lack seeds, say)."""
    return [k for k in PROBLEM_KEYS if k in results.columns]


def distinct_keys(results: pd.DataFrame) -> list[str]:
    """The :data:`DISTINCT_KEYS` present in ``results``."""
    return [k for k in DISTINCT_KEYS if k in results.columns]


def check_one_row_per_problem(results: pd.DataFrame, solver_col: str = "solver_label") -> None:
    """Raise ``ValueError`` when two rows share a problem and a solver: the keys do not tell the
    rows apart, and any per-problem table would merge them.
    """
    keys = problem_keys(results) + [solver_col]
    dup = results.duplicated(keys, keep=False)
    if dup.any():
        example = results.loc[dup, keys].iloc[0].to_dict()
        raise ValueError(
            f"{int(dup.sum())} rows share their problem keys and solver (e.g. {example}); "
            f"a problem is one combination of {problem_keys(results)}"
        )


def group_labels(results: pd.DataFrame, like: pd.DataFrame | None = None) -> pd.Series:
    """Each row's group: its figure, or ``figure/goal_set`` where the figure has several goal sets
    (in ``like`` when given: a history table takes its groups from its results).
    """
    figure = results["figure"].astype(str)
    if "goal_set" not in results.columns:
        return figure.rename("group")
    ref = results if like is None else like
    counts = ref.assign(figure=ref["figure"].astype(str)).groupby("figure")["goal_set"].nunique()
    several = figure.map(counts).fillna(1) > 1
    return figure.where(~several, figure + "/" + results["goal_set"].astype(str)).rename("group")


def with_groups(df: pd.DataFrame, like: pd.DataFrame | None = None) -> pd.DataFrame:
    """``df`` with a ``group`` column (:func:`group_labels`) if it has none."""
    if "group" in df.columns:
        return df
    return (
        df.assign(group=group_labels(df, like))
        if "figure" in df.columns
        else df.assign(group="(all)")
    )


def group_order(df: pd.DataFrame) -> list[str]:
    """Group labels ordered by DoF (when known), then by name."""
    df = with_groups(df)
    if "dof" in df.columns:
        d = df.groupby("group")["dof"].min()
        return sorted(d.index, key=lambda g: (d[g], g))
    return sorted(df["group"].unique())
