"""Summary tables of a run's results (pandas DataFrames; formatting is the writers' job).

Success rates carry Wilson 95 % intervals; times are shifted geometric means with failures
included (at the time limit, or at their measured time — :func:`effective_times` says which).
Refused cases (status ``refused``: the back end does not take the problem, so nothing ran) are
not failures: every rate and time here is over the cases that ran (:func:`taken`), and
:func:`refusals` lists the refused ones apart.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd

from nlpik.reports.run_data import ERROR_COLUMNS, VIOLATION_COLUMNS
from nlpik.reports.stats import shifted_geometric_mean, wilson_interval

#: The status of a case whose back end does not take its problem (nothing ran).
REFUSED = "refused"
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
#: How failed solves enter time statistics.
FAILURE_POLICIES = ("time_limit", "measured")


def taken(results: pd.DataFrame) -> pd.DataFrame:
    """The rows of cases that ran: every status but ``refused``."""
    if "status" not in results.columns:
        return results
    return results[results["status"].astype(str) != REFUSED]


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


def settings_of(results: pd.DataFrame) -> pd.Series:
    """The parsed ``settings`` JSON of each row ({} when absent or unreadable)."""
    if "settings" not in results.columns:
        return pd.Series([{}] * len(results), index=results.index, dtype=object)

    def parse(s):
        if isinstance(s, dict):
            return s
        try:
            v = json.loads(s) if isinstance(s, str) and s else {}
        except ValueError:
            return {}
        return v if isinstance(v, dict) else {}

    return results["settings"].map(parse)


def time_limits(results: pd.DataFrame) -> pd.Series:
    """Each row's ``time_limit`` setting [s] (NaN where none was set)."""

    def tl(d):
        v = d.get("time_limit")
        return (
            float(v)
            if isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0
            else math.nan
        )

    return settings_of(results).map(tl).astype(float)


def effective_times(results: pd.DataFrame, failures: str = "time_limit") -> tuple[pd.Series, str]:
    """Solve times [s] for statistics, failures included, and a sentence saying how.

    ``failures="time_limit"``: a failed solve counts at max(its time, its time limit) where a
    limit was set (also when no solve ran and its time is NaN), else at its measured time.
    ``"measured"``: every solve at its measured time.  Times still NaN (no solve ran, no limit)
    stay NaN, and the sentence says how many; statistics leave them out.
    """
    if failures not in FAILURE_POLICIES:
        raise ValueError(f"failures must be one of {FAILURE_POLICIES}; got {failures!r}")
    t = results["solve_time"].astype(float)
    if failures == "measured":
        out, how = t, "failed solves count at their measured time"
    else:
        tl = time_limits(results)
        failed = ~results["success"].astype(bool)
        has = failed & tl.notna()
        if not tl.notna().any():
            out, how = t, "no time limit was set, so failed solves count at their measured time"
        else:
            out = t.where(~has, np.fmax(t, tl))
            limits = sorted(set(tl[tl.notna()].round(9)))
            shown = ", ".join(f"{v:g} s" for v in limits[:4]) + (" ..." if len(limits) > 4 else "")
            rest = (
                ""
                if has.sum() == failed.sum()
                else "; failures without a limit count at their measured time"
            )
            how = f"failed solves count at the time limit ({shown}){rest}"
    missing = int(out.isna().sum())
    if missing:
        how += f"; {missing} solve(s) with no time (no solve ran) are left out"
    return out, how


def success_table(
    results: pd.DataFrame, by=("solver_label",), confidence: float = 0.95
) -> pd.DataFrame:
    """Per group: ``n``, ``successes``, ``rate`` and the Wilson interval ``ci_low``, ``ci_high``,
    over the cases that ran (refused ones left out: :func:`taken`)."""
    results = taken(results)
    rows = []
    for key, g in results.groupby(list(by), sort=True):
        key = key if isinstance(key, tuple) else (key,)
        n, k = len(g), int(g["success"].sum())
        lo, hi = wilson_interval(k, n, confidence)
        rows.append(
            {
                **dict(zip(by, key, strict=True)),
                "n": n,
                "successes": k,
                "rate": k / n,
                "ci_low": lo,
                "ci_high": hi,
            }
        )
    return pd.DataFrame(rows)


def time_table(
    results: pd.DataFrame, by=("solver_label",), shift: float = 0.010, failures: str = "time_limit"
) -> tuple[pd.DataFrame, str]:
    """Shifted geometric mean of solve times [s] per group, failures included, and how they count.

    Columns: ``shgeom`` [s], ``relative`` (to the best group; 1.0 is the fastest — within each
    figure when ``by`` has ``figure``), ``median`` [s] of the *measured* times (failures
    included at their measured time), ``n``.
    """
    results = taken(results)
    t, how = effective_times(results, failures)
    frame = results[list(by)].assign(_t=t, _measured=results["solve_time"].astype(float))
    rows = []
    for key, g in frame.groupby(list(by), sort=True):
        key = key if isinstance(key, tuple) else (key,)
        rows.append(
            {
                **dict(zip(by, key, strict=True)),
                "n": len(g),
                "shgeom": shifted_geometric_mean(g["_t"].dropna(), shift),
                "median": float(g["_measured"].median()),
            }
        )
    out = pd.DataFrame(rows)
    if out.empty:
        return out, how
    within = [c for c in by if c != "solver_label"]
    best = out.groupby(within)["shgeom"].transform("min") if within else out["shgeom"].min()
    out["relative"] = out["shgeom"] / best
    return out, how


def summary_table(
    results: pd.DataFrame, by=("solver_label",), shift: float = 0.010, failures: str = "time_limit"
) -> tuple[pd.DataFrame, str]:
    """Success rates (with Wilson CI) and shifted geometric mean times side by side."""
    s = success_table(results, by)
    t, how = time_table(results, by, shift, failures)
    ran = taken(results)
    it = (
        ran.groupby(list(by), sort=True)["iterations"].median().rename("median_iterations")
        if "iterations" in ran.columns
        else None
    )
    out = s.merge(t.drop(columns="n"), on=list(by))
    if it is not None:
        out = out.merge(it.reset_index(), on=list(by))
    return out, how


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
    for label, d in zip(results["solver_label"], settings_of(results), strict=True):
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
    st = settings_of(frame)
    out = pd.DataFrame(
        {
            "solver_label": frame["solver_label"].to_numpy(),
            "max_iter": st.map(lambda d: _setting(d, "max_iter")).to_numpy(float),
            "time_limit": st.map(lambda d: _setting(d, "time_limit")).to_numpy(float),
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
    cap = settings_of(frame).map(lambda d: _setting(d, "max_iter")).to_numpy(float)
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
