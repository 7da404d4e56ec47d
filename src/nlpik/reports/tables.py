"""Summary tables of a run's results (pandas DataFrames; formatting is the writers' job).

Success rates carry Wilson 95 % intervals over distinct problems; times are shifted geometric
means with failures included at one penalty per study (:mod:`nlpik.reports.rates`, whose tables
are re-exported here).  Refused cases (status ``refused``: the back end does not take the
problem, so nothing ran) are not failures: every rate and time here is over the cases that ran
(:func:`taken`), and :func:`refusals` lists the refused ones apart.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd

from nlpik.reports.rates import (
    FAILURE_POLICIES,
    REFUSED,
    TimeRule,
    effective_times,
    success_table,
    summary_table,
    taken,
    time_limits,
    time_rule,
    time_table,
)
from nlpik.reports.run_data import (
    ERROR_COLUMNS,
    VIOLATION_COLUMNS,
    setting_values,
    settings_codes,
    settings_of,
)

__all__ = [
    "FAILURE_POLICIES",
    "REFUSED",
    "STATUS_ORDER",
    "TimeRule",
    "budgets",
    "build_times",
    "cap_stops",
    "effective_times",
    "error_messages",
    "failure_errors",
    "label_backends",
    "label_settings",
    "reference_settings",
    "refusals",
    "settings_of",
    "settings_summary",
    "setup_times",
    "status_counts",
    "success_table",
    "summary_table",
    "taken",
    "time_limits",
    "time_rule",
    "time_split",
    "time_table",
]

#: Unified statuses in report order (anything else a runner writes is listed after these).
STATUS_ORDER = (
    "success",
    "max_iter",
    "time_limit",
    "infeasible",
    "local_minimum",
    "error",
    "timeout",
    REFUSED,
)


def refusals(results: pd.DataFrame) -> pd.DataFrame:
    """Refused cases per solver_label and goal set, with the back end's reason (its message's
    first line).  Columns: ``solver_label``, ``goal_set``, ``cases``, ``reason``."""
    cols = ["solver_label", "goal_set", "cases", "reason"]
    if "status" not in results.columns:
        return pd.DataFrame(columns=cols)
    ref = results[results["status"].astype(str) == REFUSED]
    if ref.empty:
        return pd.DataFrame(columns=cols)
    reason = (
        ref["message"].fillna("").astype(str).str.split("\n").str[0] if "message" in ref else ""
    )
    goal_set = ref["goal_set"].astype(str) if "goal_set" in ref else "(all)"
    frame = pd.DataFrame(
        {"solver_label": ref["solver_label"], "goal_set": goal_set, "reason": reason}
    )
    out = (
        frame.groupby(["solver_label", "goal_set"], sort=True)
        .agg(cases=("reason", "size"), reason=("reason", "first"))
        .reset_index()
    )
    return out[cols]


def status_counts(results: pd.DataFrame) -> pd.DataFrame:
    """Solves per solver_label (rows) and status (columns, :data:`STATUS_ORDER` first), with a
    total."""
    counts = pd.crosstab(results["solver_label"], results["status"])
    known = [s for s in STATUS_ORDER if s in counts.columns]
    other = sorted(c for c in counts.columns if c not in STATUS_ORDER)
    counts = counts[known + other]
    counts["total"] = counts.sum(axis=1)
    counts.columns.name = None
    return counts


def error_messages(results: pd.DataFrame, per_solver: int = 3, width: int = 160) -> pd.DataFrame:
    """The commonest first lines of the messages of ``error`` and ``timeout`` solves.

    Columns: ``solver_label``, ``status``, ``count``, ``message`` (cut to ``width`` characters),
    at most ``per_solver`` rows per solver_label, commonest first.
    """
    cols = ["solver_label", "status", "count", "message"]
    if "message" not in results.columns:
        return pd.DataFrame(columns=cols)
    bad = results[results["status"].isin(["error", "timeout"])]
    if bad.empty:
        return pd.DataFrame(columns=cols)
    first = (
        bad["message"].fillna("").astype(str).str.strip().str.split("\n").str[0].str.slice(0, width)
    )
    frame = bad[["solver_label", "status"]].assign(message=first.replace("", "(no message)"))
    counts = frame.value_counts(["solver_label", "status", "message"]).rename("count").reset_index()
    counts = counts.sort_values(
        ["solver_label", "count", "message"], ascending=[True, False, True], kind="stable"
    )
    return counts.groupby("solver_label", sort=True).head(per_solver)[cols].reset_index(drop=True)


def failure_errors(results: pd.DataFrame) -> pd.DataFrame:
    """Median goal errors and violations of the *failed* solves per solver_label, with ``failures``.

    Columns present in the results only; a measure no goal had stays NaN.
    """
    results = taken(results)
    cols = [c for c in (*ERROR_COLUMNS, *VIOLATION_COLUMNS) if c in results.columns]
    failed = results[~results["success"].astype(bool)]
    labels = sorted(results["solver_label"].unique())
    med = failed.groupby("solver_label")[cols].median() if cols else pd.DataFrame(index=labels)
    med = med.reindex(labels)
    med.insert(
        0, "failures", failed.groupby("solver_label").size().reindex(labels).fillna(0).astype(int)
    )
    return med


def setup_times(results: pd.DataFrame) -> pd.DataFrame:
    """Per solver_label: ``solves``, ``total_setup`` and ``max_setup`` [s] (preparing the back end;
    near 0 where a prepared one was reused) and ``median_solve`` [s] (measured, failures included).

    Setup (compilation) is reported apart from the solve times, as the design asks.
    """
    results = taken(results)
    agg = {"solves": ("solve_time", "size"), "median_solve": ("solve_time", "median")}
    if "setup_time" in results.columns:
        agg["total_setup"] = ("setup_time", "sum")
        agg["max_setup"] = ("setup_time", "max")
    return results.groupby("solver_label").agg(**agg)


def build_times(results: pd.DataFrame) -> pd.DataFrame:
    """Per figure and goal set: ``builds`` (rows with a build time > 0: the runner charges a
    problem's build to the case that triggered it) and ``total_build`` [s].  Empty without the
    ``build_time`` column."""
    keys = [k for k in ("figure", "goal_set") if k in results.columns]
    if "build_time" not in results.columns:
        return pd.DataFrame(columns=[*keys, "builds", "total_build"])
    b = results["build_time"].astype(float)
    frame = results[keys].assign(builds=(b > 0).astype(int), total_build=b.fillna(0.0))
    return frame.groupby(keys, sort=True)[["builds", "total_build"]].sum().reset_index()


def label_settings(results: pd.DataFrame) -> dict[str, dict[str, str]]:
    """Resolved settings per solver_label (sorted), key (sorted) -> value as JSON text.

    When one label ran with several settings (it should not), the values are joined by ' | '.
    """
    seen: dict[str, dict[str, set]] = {}
    codes, distinct = settings_codes(results)
    pairs = pd.DataFrame({"label": results["solver_label"].to_numpy(), "code": codes})
    pairs = pairs.drop_duplicates()  # each label's distinct settings, not every row's
    for label, code in zip(pairs["label"], pairs["code"], strict=True):
        d = distinct[code]
        row = seen.setdefault(label, {})
        for k, v in d.items():
            row.setdefault(k, set()).add(json.dumps(v, sort_keys=True, default=repr))
    return {
        label: {k: " | ".join(sorted(row[k])) for k in sorted(row)}
        for label, row in sorted(seen.items())
    }


def label_backends(results: pd.DataFrame) -> dict[str, str]:
    """The back end (column ``solver``) of each solver_label; empty without that column."""
    if "solver" not in results.columns:
        return {}
    return results.groupby("solver_label")["solver"].first().astype(str).to_dict()


def reference_settings(solver: str | None) -> dict[str, str]:
    """What a setting of back end ``solver`` is compared with, as JSON text: nlpik's common
    default for the common keys (``max_iter``, ``time_limit``, ...), else the back end's own
    default.  Only the common keys for a back end not registered here."""
    from nlpik.errors import SolverError
    from nlpik.solvers.base import COMMON_SETTINGS, get_solver

    try:
        own = get_solver(solver).settings if solver else {}
    except SolverError:
        own = {}
    return {
        k: json.dumps(v, sort_keys=True, default=repr)
        for k, v in {**own, **COMMON_SETTINGS}.items()
    }


def settings_summary(
    results: pd.DataFrame, swept: dict[str, list[str]] | None = None
) -> tuple[dict[str, str], dict[str, dict[str, str]]]:
    """(common, per label): the settings worth showing — those that differ from
    :func:`reference_settings` of the label's back end (column ``solver``), or that the config
    swept for it (``swept``: label -> keys) — as key -> JSON text.

    With two labels or more, the shown settings every label has with the same value are
    ``common`` and left out of the per-label ones.
    """
    full = label_settings(results)
    backend = label_backends(results)
    swept = swept or {}
    shown = {}
    for label, row in full.items():
        ref = reference_settings(backend.get(label))
        shown[label] = {
            k: v for k, v in row.items() if ref.get(k) != v or k in swept.get(label, ())
        }
    common: dict[str, str] = {}
    if len(shown) > 1:
        first, *rest = shown.values()
        common = {k: v for k, v in first.items() if all(r.get(k) == v for r in rest)}
    return common, {
        label: {k: v for k, v in row.items() if k not in common} for label, row in shown.items()
    }


def _setting(d: dict, key: str) -> float:
    v = d.get(key)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan


def budgets(results: pd.DataFrame) -> pd.DataFrame:
    """Per solver_label: the iteration cap ``max_iter`` and ``time_limit`` [s] it ran with (NaN
    where none was set; the largest where rows differ)."""
    frame = taken(results)
    out = pd.DataFrame(
        {
            "solver_label": frame["solver_label"].to_numpy(),
            "max_iter": setting_values(frame, lambda d: _setting(d, "max_iter")),
            "time_limit": setting_values(frame, lambda d: _setting(d, "time_limit")),
        }
    )
    return out.groupby("solver_label", sort=True).max()


def cap_stops(results: pd.DataFrame) -> pd.DataFrame:
    """Per solver_label: ``solves``, ``failures`` and ``at_cap`` — failures that stopped on the
    iteration cap (status ``max_iter``, or as many iterations as its ``max_iter``) — with the cap.

    A back end stopped by its cap was not given enough iterations to say whether its method
    succeeds: a report says so beside its success rate.
    """
    frame = taken(results)
    cap = setting_values(frame, lambda d: _setting(d, "max_iter"))
    failed = ~frame["success"].astype(bool).to_numpy()
    it = (
        frame["iterations"].to_numpy(float)
        if "iterations" in frame
        else np.full(len(frame), np.nan)
    )
    with np.errstate(invalid="ignore"):
        at_cap = failed & ((frame["status"].astype(str).to_numpy() == "max_iter") | (it >= cap))
    out = pd.DataFrame(
        {
            "solver_label": frame["solver_label"].to_numpy(),
            "solves": 1,
            "failures": failed,
            "at_cap": at_cap,
            "max_iter": cap,
        }
    )
    return out.groupby("solver_label", sort=True).agg(
        solves=("solves", "sum"),
        failures=("failures", "sum"),
        at_cap=("at_cap", "sum"),
        max_iter=("max_iter", "max"),
    )


def _parts(text) -> dict:
    try:
        d = json.loads(text) if isinstance(text, str) and text else {}
    except ValueError:
        return {}
    return d if isinstance(d, dict) else {}


def time_split(results: pd.DataFrame, top: int = 3) -> pd.DataFrame:
    """Where each solver label's solve time goes, over its solves whose evaluations were timed
    (``eval_time`` known): ``timed`` solves (of ``solves``), ``median_solve`` and ``median_eval``
    [s], ``eval_share`` (median over solves of eval_time / solve_time) and ``parts``: the ``top``
    timed parts by total time with their share of the summed solve time, e.g.
    ``"nlp_hess_l 41 %, QP 20 %"`` (from ``eval_stats``).  Empty without the columns."""
    cols = ["solver_label", "solves", "timed", "median_solve", "median_eval", "eval_share", "parts"]
    if "eval_time" not in results.columns:
        return pd.DataFrame(columns=cols)
    ran = taken(results)
    rows = []
    for label, g in ran.groupby("solver_label", sort=True):
        t = g[g["eval_time"].notna() & g["solve_time"].notna()]
        if t.empty:
            rows.append(
                {
                    "solver_label": label,
                    "solves": len(g),
                    "timed": 0,
                    "median_solve": np.nan,
                    "median_eval": np.nan,
                    "eval_share": np.nan,
                    "parts": "",
                }
            )
            continue
        totals: dict[str, float] = {}
        for text in t.get("eval_stats", pd.Series(dtype=object)):
            for name, v in _parts(text).items():
                totals[name] = totals.get(name, 0.0) + float(v.get("t", 0.0))
        whole = float(t["solve_time"].sum())
        parts = (
            ", ".join(
                f"{name} {100 * v / whole:.0f} %"
                for name, v in sorted(totals.items(), key=lambda kv: -kv[1])[:top]
            )
            if whole > 0
            else ""
        )
        share = (t["eval_time"] / t["solve_time"].where(t["solve_time"] > 0)).median()
        rows.append(
            {
                "solver_label": label,
                "solves": len(g),
                "timed": len(t),
                "median_solve": float(t["solve_time"].median()),
                "median_eval": float(t["eval_time"].median()),
                "eval_share": float(share),
                "parts": parts,
            }
        )
    return pd.DataFrame(rows, columns=cols)
