"""Summary tables: failure time policies, shifted geometric means, status counts and the errors of
failures, each against a hand computation on a tiny table."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from nlpik.reports.tables import (
    build_times,
    effective_times,
    error_messages,
    failure_errors,
    label_settings,
    settings_summary,
    status_counts,
    success_table,
    summary_table,
    time_rule,
    time_table,
)


def tiny() -> pd.DataFrame:
    """Solver A: 2 ms success, 0.1 s failure (limit 1 s).  Solver B: 5 ms and 20 ms successes, no
    limit."""
    a = json.dumps({"time_limit": 1.0, "max_iter": 100})
    b = json.dumps({"time_limit": None, "max_iter": 50, "damping": 0.1})
    return pd.DataFrame(
        {
            "case_id": [
                "f/g/t0/rest/A/r0",
                "f/g/t1/rest/A/r0",
                "f/g/t0/rest/B/r0",
                "f/g/t1/rest/B/r0",
            ],
            "figure": ["f"] * 4,
            "solver_label": ["A", "A", "B", "B"],
            "status": ["success", "max_iter", "success", "success"],
            "success": [True, False, True, True],
            "solve_time": [0.002, 0.1, 0.005, 0.020],
            "settings": [a, a, b, b],
            "iterations": [3, 100, 7, 9],
            "err_position": [1e-5, 0.04, 1e-6, 2e-6],
            "err_orientation": [np.nan] * 4,
        }
    )


def test_failures_count_at_the_time_limit_or_measured():
    t, how = effective_times(tiny(), "time_limit")
    np.testing.assert_allclose(t, [0.002, 1.0, 0.005, 0.020])
    assert "one penalty, the study's time limit (1 s)" in how
    t, how = effective_times(tiny(), "measured")
    np.testing.assert_allclose(t, [0.002, 0.1, 0.005, 0.020])
    assert "measured" in how


def test_without_any_time_limit_the_policy_says_measured():
    df = tiny().assign(settings="{}")
    t, how = effective_times(df, "time_limit")
    np.testing.assert_allclose(t, df["solve_time"])
    assert "no time limit" in how


def test_time_table_shgeom_and_relative_by_hand():
    t, _ = time_table(tiny(), rule=time_rule(tiny(), shift=0.010))
    t = t.set_index("solver_label")
    sa = math.sqrt((0.002 + 0.01) * (1.0 + 0.01)) - 0.01
    sb = math.sqrt((0.005 + 0.01) * (0.020 + 0.01)) - 0.01
    assert t.loc["A", "shgeom"] == pytest.approx(sa, rel=1e-12)
    assert t.loc["B", "shgeom"] == pytest.approx(sb, rel=1e-12)
    assert t.loc["B", "relative"] == pytest.approx(1.0)
    assert t.loc["A", "relative"] == pytest.approx(sa / sb, rel=1e-12)
    # the median is of the measured times, not of the penalised ones
    assert t.loc["A", "median"] == pytest.approx((0.002 + 0.1) / 2)


def test_success_table_counts_and_summary_joins_iterations():
    s = success_table(tiny()).set_index("solver_label")
    assert (s.loc["A", "successes"], s.loc["A", "n"], s.loc["B", "rate"]) == (1, 2, 1.0)
    assert s.loc["A", "ci_low"] < 0.5 < s.loc["A", "ci_high"]
    summary, _ = summary_table(tiny())
    assert summary.set_index("solver_label").loc["A", "median_iterations"] == pytest.approx(51.5)


def test_status_counts_put_known_statuses_first_and_total():
    df = pd.concat(
        [tiny(), tiny().assign(status="weird", success=False, case_id=lambda d: d.case_id + "x")],
        ignore_index=True,
    )
    c = status_counts(df)
    assert list(c.columns) == ["success", "max_iter", "weird", "total"]
    assert c.loc["A"].tolist() == [1, 1, 2, 4]
    assert c.loc["B"].tolist() == [2, 0, 2, 4]


def test_failure_errors_are_medians_over_failures_only():
    fe = failure_errors(tiny())
    assert fe.loc["A", "failures"] == 1 and fe.loc["A", "err_position"] == pytest.approx(0.04)
    assert fe.loc["B", "failures"] == 0 and math.isnan(fe.loc["B", "err_position"])


def test_label_settings_list_every_key_per_label():
    assert label_settings(tiny()) == {
        "A": {"max_iter": "100", "time_limit": "1.0"},
        "B": {"damping": "0.1", "max_iter": "50", "time_limit": "null"},
    }
    df = tiny().assign(
        settings=[json.dumps({"max_iter": 100}), json.dumps({"max_iter": 7})] + [json.dumps({})] * 2
    )
    assert label_settings(df) == {"A": {"max_iter": "100 | 7"}, "B": {}}


def test_settings_summary_shows_what_differs_from_the_defaults_or_was_swept():
    # no back end column: the common keys against nlpik's common defaults (max_iter 200, no time
    # limit), every other key shown
    common, shown = settings_summary(tiny())
    assert common == {}
    assert shown == {
        "A": {"max_iter": "100", "time_limit": "1.0"},
        "B": {"damping": "0.1", "max_iter": "50"},
    }
    # B is dls, whose own damping default is 0.1: hidden, unless the config swept it
    df = tiny().assign(solver=["ipopt", "ipopt", "dls", "dls"])
    assert settings_summary(df)[1]["B"] == {"max_iter": "50"}
    assert settings_summary(df, swept={"B": ["damping"]})[1]["B"] == {
        "damping": "0.1",
        "max_iter": "50",
    }
    # shown settings shared by every label are said once; a default shared by all is not shown
    same = json.dumps({"max_iter": 200, "tol": 1e-6, "damping": 0.1})
    common, shown = settings_summary(df.assign(settings=same))
    assert common == {"tol": "1e-06"} and shown == {"A": {"damping": "0.1"}, "B": {}}


def test_build_times_count_the_rows_that_built_a_problem():
    df = tiny().assign(goal_set="g", build_time=[0.3, 0.0, 0.0, 0.2])
    bt = build_times(df)
    assert bt[["figure", "goal_set", "builds"]].values.tolist() == [["f", "g", 2]]
    assert bt["total_build"].iloc[0] == pytest.approx(0.5)


def test_error_messages_keep_the_commonest_first_lines_per_solver():
    df = pd.concat([tiny()] * 3, ignore_index=True)
    df["status"] = ["error", "success", "error", "timeout"] * 3
    df["message"] = ["boom\ntraceback", "", "bad", "killed"] * 2 + ["boom", "", "bad", ""]
    em = error_messages(df, per_solver=1)
    assert em.values.tolist() == [["A", "error", 3, "boom"], ["B", "error", 3, "bad"]]
    em = error_messages(df)
    assert em[em.solver_label == "B"][["status", "count", "message"]].values.tolist() == [
        ["error", 3, "bad"],
        ["timeout", 2, "killed"],
        ["timeout", 1, "(no message)"],
    ]


def test_a_row_with_no_solve_time_counts_at_the_limit_or_is_left_out():
    df = pd.concat(
        [
            tiny(),
            tiny().iloc[[1]].assign(case_id="f/g/t2/rest/A/r0", solve_time=np.nan, status="error"),
        ],
        ignore_index=True,
    )
    t, how = effective_times(df, "time_limit")
    assert t.iloc[-1] == 1.0 and "left out" not in how
    table, how = time_table(df, rule=time_rule(df, shift=0.010, failures="measured"))
    assert "1 solve(s) with no time" in how
    a = table.set_index("solver_label").loc["A"]
    assert a["n"] == 3 and a["shgeom"] == pytest.approx(math.sqrt(0.012 * 0.11) - 0.01, rel=1e-12)
