"""A study's statistics as a reviewer checks them: the shift of the geometric means chosen from the
solve times (a back end exactly 3x slower shows 3.0x), one failure penalty for the whole study,
success intervals over distinct problems (scipy's Wilson interval on the problem count, not the
solve count) and the performance profile at τ = ∞ and its other edges."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from scipy.stats import binomtest

from nlpik.reports.rates import success_table, summary_table, time_rule, time_table
from nlpik.reports.run_data import ReportError
from nlpik.reports.stats import performance_profile, performance_ratios, study_shift


def study(times: dict[str, np.ndarray], ok=None, limits=None, reps: int = 1) -> pd.DataFrame:
    """One row per (solver, problem, repetition): solve times [s], successes, time limits."""
    rows = []
    for label, t in times.items():
        limit = (limits or {}).get(label, 2.0)
        for i, v in enumerate(np.asarray(t, float)):
            for r in range(reps):
                rows.append(
                    {
                        "case_id": f"f/g/t{i}/rest/{label}/r{r}",
                        "figure": "f",
                        "goal_set": "g",
                        "target": i,
                        "start": "rest",
                        "start_seed": -1,
                        "repetition": r,
                        "solver": label,
                        "solver_label": label,
                        "status": "success" if ok is None or ok[label][i] else "local_minimum",
                        "success": True if ok is None else bool(ok[label][i]),
                        "solve_time": float(v),
                        "settings": json.dumps({"time_limit": limit}),
                        "iterations": 10,
                    }
                )
    return pd.DataFrame(rows)


def spread(n: int, seed: int, log: bool) -> np.ndarray:
    """Solve times of 0.1-25 ms, log-uniform or uniform."""
    rng = np.random.default_rng(seed)
    if log:
        return np.exp(rng.uniform(np.log(1e-4), np.log(25e-3), n))
    return rng.uniform(1e-4, 25e-3, n)


@pytest.mark.parametrize("log", [True, False])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_back_end_exactly_three_times_slower_shows_three(log, seed):
    t = spread(200, seed, log)
    df = study({"fast": t, "slow": 3 * t})
    table, how = summary_table(df)
    rel = table.set_index("solver_label")["relative"]
    assert rel["fast"] == 1.0 and rel["slow"] == pytest.approx(3.0, abs=0.1)
    # the shift is printed and follows the documented rule: 1 % of the 10th percentile
    shift = time_rule(df).shift
    assert shift == pytest.approx(0.01 * np.quantile(np.concatenate([t, 3 * t]), 0.1))
    assert f"{shift * 1e6:.3g} µs" in how
    # the old fixed shift of 10 ms shrank the ratio on these times
    old, _ = time_table(df, rule=time_rule(df, shift=0.010))
    assert old.set_index("solver_label")["relative"]["slow"] < 2.9


def test_study_shift_uses_successful_times_and_falls_back():
    assert study_shift([1.0, 2.0, 3.0, 1000.0], [True, True, True, False]) == pytest.approx(
        0.01 * np.quantile([1.0, 2.0, 3.0], 0.1)
    )
    assert study_shift([4.0, 5.0], [False, False]) == pytest.approx(0.01 * 4.1)
    assert study_shift([np.nan, 0.0]) == 1e-6


def test_every_failure_counts_at_one_penalty_the_study_time_limit():
    # A fails quickly with its 1 s limit, B slowly with its 3 s limit: both count at 3 s
    t = np.array([0.01, 0.5])
    ok = {"A": [True, False], "B": [True, False]}
    df = study({"A": t, "B": t}, ok, limits={"A": 1.0, "B": 3.0})
    rule = time_rule(df, shift=1e-3)
    assert rule.penalty == 3.0 and "the study's time limit (3 s)" in rule.how
    table, _ = time_table(df, rule=rule)
    expect = math.sqrt((0.01 + 1e-3) * (3.0 + 1e-3)) - 1e-3
    assert table["shgeom"].tolist() == pytest.approx([expect, expect], rel=1e-12)
    # a larger penalty is taken as given; one below the time limit is refused
    assert time_rule(df, penalty=10.0).penalty == 10.0
    with pytest.raises(ReportError, match="below the study's time limit 3 s"):
        time_rule(df, penalty=2.0)
    with pytest.raises(ReportError, match="must be > 0"):
        time_rule(df, shift=0.0)


@pytest.mark.parametrize("reps", [1, 5])
def test_success_interval_counts_distinct_problems_not_repetitions(reps):
    ok = {"A": [True] * 7 + [False] * 3}
    df = study({"A": np.full(10, 0.01)}, ok, reps=reps)
    row = success_table(df).iloc[0]
    ci = binomtest(7, 10).proportion_ci(confidence_level=0.95, method="wilson")
    assert (row["n"], row["problems"], row["rate"]) == (10 * reps, 10, 0.7)
    assert (row["ci_low"], row["ci_high"]) == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_repetitions_sharpen_a_problem_time_by_their_median():
    df = study({"A": [0.01, 0.02]}, reps=3)
    df.loc[df["target"] == 0, "solve_time"] = [0.01, 0.05, 0.011]  # an outlier repetition
    rule = time_rule(df, shift=1e-3)
    t, _ = time_table(df, rule=rule)
    expect = math.sqrt((0.011 + 1e-3) * (0.02 + 1e-3)) - 1e-3
    assert t["shgeom"].iloc[0] == pytest.approx(expect, rel=1e-12)
    r = performance_ratios(pd.concat([df, study({"B": [0.012, 0.01]}, reps=3)]))
    assert len(r) == 2 and r["A"].tolist() == pytest.approx([1.0, 2.0])


def test_profile_at_infinity_counts_only_solved_problems():
    ok = {"A": [True, False, True, False], "B": [False, False, True, True]}
    df = study({"A": [1.0, 1.0, 1.0, 1.0], "B": [2.0, 1.0, 4.0, 0.5]}, ok)
    r = performance_ratios(df)
    rho = performance_profile(r, [0.5, 1.0, 4.0, np.inf])
    assert rho["A"].tolist() == [0.0, 0.5, 0.5, 0.5]
    assert rho["B"].tolist() == [0.0, 0.25, 0.5, 0.5]
    # a NaN ratio is a failure; a NaN tau is an error; no problems give NaN
    assert performance_profile(pd.DataFrame({"X": [np.nan, 1.0]}), [np.inf])["X"].iloc[0] == 0.5
    with pytest.raises(ValueError, match="NaN"):
        performance_profile(r, [np.nan])
    assert np.isnan(performance_profile(r.iloc[:0], [1.0, np.inf]).to_numpy()).all()
