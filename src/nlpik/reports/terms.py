"""The terms each solver label ran on, stated beside its results: its starts, what stops it, and
how accurate its successes are.

A comparison is fair only on equal terms: a back end that restarts from random points while the
others start once, or that stops as soon as the success tolerance is met while the others
converge to 1e-10, wins by its terms, not its method.  :func:`terms_table` makes each visible:

- ``starts``: ``1``, or restarts within the time limit with the attempts observed (median and
  largest, from the solves' messages: ``N attempts``);
- ``stops``: what ended its successful solves, as the back end reports it (the commonest raw
  statuses: ``fastpath/certified`` is the fast path's certificate at the problem's tolerances,
  ``Solve_Succeeded`` IPOPT's own convergence test); every back end stops on the problem's
  tolerances, in its own way (:mod:`nlpik.experiments.equal_terms`);
- the error of its successes per measure, median and worst, so a looser stop shows as errors
  near the tolerance rather than near zero.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd

from nlpik.measures import GOAL_MEASURES
from nlpik.reports.rates import taken
from nlpik.reports.run_data import settings_of

#: Back ends that restart on their own when their ``restarts`` setting is true.
RESTARTING = ("auto", "fastpath")
_ATTEMPTS = re.compile(r"(\d+) attempts")


def attempts(message) -> float:
    """The number of starts a solve's message reports (``N attempts``), else 1; NaN when the
    message is missing."""
    if not isinstance(message, str):
        return math.nan
    m = _ATTEMPTS.search(message)
    return float(m.group(1)) if m else 1.0


def restarts_of(solver: str, settings: dict) -> bool:
    """Whether a solve of back end ``solver`` with ``settings`` restarts from random starts."""
    if solver == "restarts":
        return True
    return solver in RESTARTING and bool(settings.get("restarts"))


def _starts(g: pd.DataFrame, st: dict, solver: str) -> str:
    if not restarts_of(solver, st):
        return "1"
    tl = st.get("time_limit")
    within = f"restarts ≤ {tl:g} s" if isinstance(tl, (int, float)) else "restarts"
    n = g["message"].map(attempts).dropna() if "message" in g else pd.Series(dtype=float)
    if n.empty:
        return within
    return f"{within} (median {n.median():g}, max {n.max():g})"


def _stops(g: pd.DataFrame) -> str:
    won = g[g["success"].astype(bool)]
    if "raw_status" not in won or won.empty:
        return "–"
    # restarts reports its successful attempt's own status after "success/"
    counts = won["raw_status"].astype(str).str.replace("success/", "", n=1).value_counts()
    return ", ".join(f"{s} {100 * c / len(won):.0f} %" for s, c in counts.head(2).items())


def accuracy_columns(results: pd.DataFrame) -> list[tuple[str, str, str]]:
    """(column, measure name, unit) of the goal-error measures some success has."""
    won = taken(results)
    won = won[won["success"].astype(bool)]
    return [
        (m.column, m.name, m.unit)
        for m in GOAL_MEASURES
        if m.column in won.columns and won[m.column].notna().any()
    ]


def terms_table(results: pd.DataFrame, by=("solver_label",)) -> pd.DataFrame:
    """Per group of ``by``: ``starts`` and ``stops`` (text, from the label's settings and its
    solves), and for each measure of :func:`accuracy_columns` the median and worst error of the
    successes (``<column>_median``, ``<column>_worst``; NaN without successes)."""
    ran = taken(results)
    cols = accuracy_columns(ran)
    st = settings_of(ran)
    rows = []
    for key, g in ran.groupby(list(by), sort=True):
        key = key if isinstance(key, tuple) else (key,)
        s = st.loc[g.index[0]]
        solver = str(g["solver"].iloc[0]) if "solver" in g else ""
        row = {**dict(zip(by, key, strict=True)), "starts": _starts(g, s, solver)}
        row["stops"] = _stops(g)
        won = g[g["success"].astype(bool)]
        for c, _, _ in cols:
            v = won[c].to_numpy(float) if c in won else np.array([])
            v = v[np.isfinite(v)]
            row[f"{c}_median"] = float(np.median(v)) if v.size else math.nan
            row[f"{c}_worst"] = float(v.max()) if v.size else math.nan
        rows.append(row)
    return pd.DataFrame(rows)
