"""One definition of a problem (every case key but the solver) and the groups reports pool over.

The plots' end points are checked against success rates counted here with plain pandas.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from report_fixtures import synthetic_results

from nlpik.experiments.problems import PROBLEM_KEYS, group_labels, problem_keys
from nlpik.reports.plots import ProfilePlot, SuccessPlot
from nlpik.reports.stats import performance_ratios


def two_start_seeds() -> pd.DataFrame:
    """Each target solved from two random starts: the rows of seed 1 are seed 0's with the
    successes drawn again, so a key without the start seed would merge them.
    """
    a = synthetic_results((7, 14), 10, seed=1)
    b = synthetic_results((7, 14), 10, seed=2)
    a = a.assign(start="random", start_seed=0, case_id=a.case_id.str.replace("/rest/", "/random0/"))
    b = b.assign(start="random", start_seed=1, case_id=b.case_id.str.replace("/rest/", "/random1/"))
    return pd.concat([a, b], ignore_index=True)


def test_a_problem_is_every_case_key_but_the_solver():
    assert set(PROBLEM_KEYS) == {
        "figure",
        "goal_set",
        "target",
        "target_seed",
        "start",
        "start_seed",
        "repetition",
    }
    df = two_start_seeds()
    assert "start_seed" in problem_keys(df)
    assert len(performance_ratios(df)) == 2 * 2 * 10  # figures × start seeds × targets


def test_rows_that_share_a_problem_and_a_solver_are_an_error_not_merged():
    df = two_start_seeds().drop(columns=["start_seed"])  # the two seeds now look alike
    with pytest.raises(ValueError, match="share their problem keys"):
        performance_ratios(df)


def _end_points(fig) -> dict[str, float]:
    (ax,) = [a for a in fig.axes if a.get_lines()]
    return {ln.get_label(): float(ln.get_ydata()[-1]) for ln in ax.get_lines()}


def test_profile_curves_end_at_each_solvers_success_rate_with_several_start_seeds():
    df = two_start_seeds()
    ends = _end_points(ProfilePlot().plot(df))
    rates = df.groupby("solver_label")["success"].mean()
    assert set(ends) == set(rates.index)
    for label, rate in rates.items():
        assert ends[label] == pytest.approx(rate)
    assert "over 40 problems" in ProfilePlot().caption(df)


def test_success_bars_are_the_success_rates_per_figure():
    df = two_start_seeds()
    fig = SuccessPlot().plot(df)
    ax = fig.axes[0]
    labels = sorted(df.solver_label.unique())
    figures = ["chain-7", "chain-14"]
    rates = df.groupby(["solver_label", "figure"])["success"].mean()
    from matplotlib.container import BarContainer

    bars = [c for c in ax.containers if isinstance(c, BarContainer)]
    assert [b.get_label() for b in bars] == labels
    for label, bar in zip(labels, bars, strict=True):
        np.testing.assert_allclose(
            [p.get_height() for p in bar.patches], [100 * rates[(label, f)] for f in figures]
        )


def test_goal_sets_of_one_figure_are_separate_groups_and_a_single_one_is_the_figure():
    df = pd.DataFrame({"figure": ["h", "h", "c", "c"], "goal_set": ["soft", "hard", "tip", "tip"]})
    assert group_labels(df).tolist() == ["h/soft", "h/hard", "c", "c"]


def test_success_plot_and_tables_do_not_pool_two_goal_sets_of_one_figure():
    from nlpik.reports.document import Table
    from nlpik.reports.results_section import result_blocks

    soft = synthetic_results((7,), 8, seed=3)
    hard = synthetic_results((7,), 8, seed=4).assign(goal_set="hard")
    hard["case_id"] = hard.case_id.str.replace("/reach/", "/hard/")
    hard["success"] = False
    hard["status"] = "local_minimum"
    df = pd.concat([soft, hard], ignore_index=True)
    ax = SuccessPlot().plot(df).axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["chain-7/hard", "chain-7/reach"]
    tables = [b for b in result_blocks(df) if isinstance(b, Table)]
    per_group = next(t for t in tables if t.columns[0] == "figure and goal set")
    hard_rows = [r for r in per_group.rows if r[0] == "chain-7/hard"]
    # success [%] of the hard goal set alone
    assert hard_rows and all(r[3] == "0.0" for r in hard_rows)
