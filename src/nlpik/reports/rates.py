"""Success rates and times of a study, under one rule for the whole study.

- **Distinct problems.** A success interval counts distinct problems (figure, goal set, target,
  start: :data:`~nlpik.experiments.problems.DISTINCT_KEYS`), not solves: the repetitions of one
  case are not independent trials.  A problem's share of successful repetitions is its success
  (1 or 0 for a deterministic solve), and a problem's time is the median over its repetitions, so
  repetitions sharpen times and leave the interval's width alone.
- **One penalty.** Every failed solve of the study counts at one time, the penalty: the study's
  time limit (the largest any of its solves ran with) unless the study gives a larger one.
- **One shift.** Shifted geometric means use the study's shift
  (:func:`~nlpik.reports.stats.study_shift`) unless one is given.

:class:`TimeRule` holds the penalty and shift and says them in a sentence the report prints.
Refused cases (nothing ran) are left out of everything here (:func:`taken`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from nlpik.experiments.problems import distinct_keys
from nlpik.reports.run_data import ReportError, setting_values
from nlpik.reports.stats import (
    SHIFT_FRACTION,
    SHIFT_QUANTILE,
    shifted_geometric_mean,
    study_shift,
    wilson_interval,
)

#: The status of a case whose back end does not take its problem (nothing ran).
REFUSED = "refused"
#: How failed solves enter time statistics: at the study's penalty, or at their measured time.
FAILURE_POLICIES = ("time_limit", "measured")


def taken(results: pd.DataFrame) -> pd.DataFrame:
    """The rows of cases that ran: every status but ``refused``."""
    if "status" not in results.columns:
        return results
    return results[results["status"].astype(str) != REFUSED]


def time_limits(results: pd.DataFrame) -> pd.Series:
    """Each row's ``time_limit`` setting [s] (NaN where none was set)."""

    def tl(d):
        v = d.get("time_limit")
        return (
            float(v)
            if isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0
            else math.nan
        )

    return pd.Series(setting_values(results, tl), index=results.index, dtype=float)


@dataclass(frozen=True)
class TimeRule:
    """How a study's times enter its statistics: the shift [s] of its geometric means and the
    penalty [s] each failure counts at (NaN: failures at their measured time), each with the clause
    saying how it was chosen."""

    shift: float
    penalty: float
    shift_how: str = ""
    failures_how: str = ""

    @property
    def how(self) -> str:
        """Both clauses, as one sentence part."""
        return "; ".join(p for p in (self.shift_how, self.failures_how) if p)

    @property
    def failures(self) -> str:
        """The failure policy: ``"time_limit"`` (at the penalty) or ``"measured"``."""
        return "measured" if math.isnan(self.penalty) else "time_limit"


def _ms(seconds: float) -> str:
    return f"{seconds * 1e3:.3g} ms" if seconds >= 1e-3 else f"{seconds * 1e6:.3g} µs"


def time_rule(
    results: pd.DataFrame,
    shift: float | None = None,
    penalty: float | None = None,
    failures: str = "time_limit",
) -> TimeRule:
    """The study's :class:`TimeRule` from its results: ``shift`` [s] if given, else
    :func:`~nlpik.reports.stats.study_shift` of the solve times; failures at ``penalty`` [s] if
    given (it must not be below any time limit of the study, or a failure would cost less than a
    slow success), else at the largest time limit; ``failures="measured"`` counts them at their
    measured time instead.

    Raises:
        ReportError: a shift that is not positive, a penalty below the study's time limit, an
            unknown failure policy.
    """
    if failures not in FAILURE_POLICIES:
        raise ReportError(f"failures must be one of {FAILURE_POLICIES}; got {failures!r}")
    ran = taken(results)
    if shift is None:
        success = ran["success"].astype(bool) if "success" in ran else None
        shift = study_shift(ran["solve_time"].astype(float), success)
        which = (
            "successful solve times"
            if success is None or success.any()
            else "solve times: none succeeded"
        )
        shift_how = (
            f"the shifted geometric mean uses the study's shift of {_ms(shift)} "
            f"({100 * SHIFT_FRACTION:g} % of the {100 * SHIFT_QUANTILE:g}th percentile of the "
            f"{which})"
        )
    else:
        if not (isinstance(shift, (int, float)) and shift > 0 and math.isfinite(shift)):
            raise ReportError(f"the shift of the geometric mean must be > 0 [s]; got {shift!r}")
        shift_how = f"the shifted geometric mean uses a shift of {_ms(shift)} (given)"
    limits = time_limits(ran).dropna()
    largest = float(limits.max()) if len(limits) else math.nan
    if penalty is not None and not (isinstance(penalty, (int, float)) and penalty > 0):
        raise ReportError(f"the failure penalty must be a positive time [s]; got {penalty!r}")
    if penalty is not None and penalty < largest:
        raise ReportError(
            f"the failure penalty {penalty:g} s is below the study's time limit {largest:g} s; "
            f"give a penalty >= {largest:g} s (a failure must not cost less than a slow success)"
        )
    if failures == "measured":
        pen, fail_how = math.nan, "failed solves count at their measured time"
    elif penalty is not None:
        pen, fail_how = float(penalty), f"every failed solve counts at the penalty {penalty:g} s"
    elif math.isnan(largest):
        pen = math.nan
        fail_how = "no time limit was set, so failed solves count at their measured time"
    else:
        pen = largest
        fail_how = (
            f"every failed solve counts at one penalty, the study's time limit ({largest:g} s)"
        )
    return TimeRule(float(shift), pen, shift_how, fail_how)


def effective_times(
    results: pd.DataFrame, failures: str = "time_limit", penalty: float | None = None
) -> tuple[pd.Series, str]:
    """Solve times [s] for statistics, failures included, and a sentence saying how.

    ``failures="time_limit"``: every failed solve counts at the study's penalty (``penalty`` [s] if
    given, else the largest time limit of the study: :func:`time_rule`), also when no solve ran
    and its time is NaN; with no time limit at all, at its measured time.  ``"measured"``: every
    solve at its measured time.  Times still NaN stay NaN, and the sentence says how many;
    statistics leave them out.
    """
    rule = time_rule(results, 1.0, penalty, failures)
    return _effective(results, rule)


def _effective(results: pd.DataFrame, rule: TimeRule) -> tuple[pd.Series, str]:
    t = results["solve_time"].astype(float)
    how = rule.failures_how
    if not math.isnan(rule.penalty):
        t = t.where(results["success"].astype(bool), rule.penalty)
    missing = int(t.isna().sum())
    if missing:
        how += f"; {missing} solve(s) with no time (no solve ran) are left out"
    return t, how


def per_problem(results: pd.DataFrame, by, rule: TimeRule) -> pd.DataFrame:
    """One row per group of ``by`` and distinct problem: ``success`` (share of its repetitions that
    succeeded), ``time`` (median of their effective times [s], NaN where none has a time),
    ``solves`` (its repetitions).  Without a ``repetition`` column every row is a problem."""
    t, _ = _effective(results, rule)
    frame = results.assign(_ok=results["success"].astype(float), _t=t.astype(float))
    if "repetition" in results.columns:
        keys = list(by) + [k for k in distinct_keys(results) if k not in by]
    else:  # which rows repeat one problem is unknown: each is a problem of its own
        keys = [*by, "_row"]
        frame = frame.assign(_row=np.arange(len(frame)))
    return (
        frame.groupby(keys, sort=True, observed=True)
        .agg(success=("_ok", "mean"), time=("_t", "median"), solves=("_ok", "size"))
        .reset_index()
    )


def success_table(
    results: pd.DataFrame, by=("solver_label",), confidence: float = 0.95
) -> pd.DataFrame:
    """Per group: ``n`` solves, ``problems`` (distinct), ``successes`` (summed over problems of
    their share of successful repetitions), ``rate`` and the Wilson interval ``ci_low``,
    ``ci_high`` over the distinct problems (refused cases left out: :func:`taken`)."""
    results = taken(results)
    cols = [*by, "n", "problems", "successes", "rate", "ci_low", "ci_high"]
    if results.empty:
        return pd.DataFrame(columns=cols)
    rows = []
    pp = per_problem(results, by, TimeRule(1.0, math.nan))
    for key, g in pp.groupby(list(by), sort=True):
        key = key if isinstance(key, tuple) else (key,)
        m, k = len(g), float(g["success"].sum())
        lo, hi = wilson_interval(k, m, confidence)
        rows.append(
            {
                **dict(zip(by, key, strict=True)),
                "n": int(g["solves"].sum()),
                "problems": m,
                "successes": k,
                "rate": k / m,
                "ci_low": lo,
                "ci_high": hi,
            }
        )
    return pd.DataFrame(rows, columns=cols)


def time_table(
    results: pd.DataFrame, by=("solver_label",), rule: TimeRule | None = None
) -> tuple[pd.DataFrame, str]:
    """Shifted geometric mean of the per-problem times [s] (:func:`per_problem`) per group,
    failures at the rule's penalty, and the rule's sentence (``rule`` defaults to
    :func:`time_rule` of ``results``: give the study's when ``results`` is a part of it).

    Columns: ``shgeom`` [s], ``relative`` (to the best group; 1.0 is the fastest — within each
    figure when ``by`` has ``figure``), ``median`` [s] of the *measured* times of all solves
    (failures included at their measured time), ``n`` solves.
    """
    results = taken(results)
    rule = rule or time_rule(results)
    _, how = _effective(results, rule)
    how = f"{rule.shift_how}; {how}"
    pp = per_problem(results, by, rule)
    measured = results.groupby(list(by), sort=True)["solve_time"]
    rows = []
    for key, g in pp.groupby(list(by), sort=True):
        key = key if isinstance(key, tuple) else (key,)
        rows.append(
            {
                **dict(zip(by, key, strict=True)),
                "n": int(g["solves"].sum()),
                "shgeom": shifted_geometric_mean(g["time"].dropna(), rule.shift),
                "median": float(measured.get_group(key).median()),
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
    results: pd.DataFrame, by=("solver_label",), rule: TimeRule | None = None
) -> tuple[pd.DataFrame, str]:
    """Success rates (Wilson CI over distinct problems) and shifted geometric mean times side by
    side, with the median iterations; and the rule's sentence."""
    s = success_table(results, by)
    t, how = time_table(results, by, rule)
    ran = taken(results)
    out = s.merge(t.drop(columns="n"), on=list(by))
    if "iterations" in ran.columns:
        it = ran.groupby(list(by), sort=True)["iterations"].median().rename("median_iterations")
        out = out.merge(it.reset_index(), on=list(by))
    return out, how


def solves_per_problem(results: pd.DataFrame) -> float:
    """The largest number of solves of one solver label on one distinct problem (its
    repetitions); 1 when every problem was solved once."""
    ran = taken(results)
    keys = ["solver_label", *distinct_keys(ran)]
    if ran.empty or len(keys) == 1:
        return 1.0
    return float(np.max(ran.groupby(keys, observed=True).size()))
