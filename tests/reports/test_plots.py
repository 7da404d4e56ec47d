"""Report plots: what they draw is checked against independent computations on their inputs
(bar heights and Wilson whiskers vs scipy, failure markers vs counts, profile end points vs
success rates, fitted slopes vs the exponent the data was made with, medians by hand)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from matplotlib.container import BarContainer, ErrorbarContainer
from report_fixtures import SOLVERS, synthetic_history, synthetic_results
from scipy.stats import binomtest

from nlpik.reports.plots import ConvergencePlot, ProfilePlot, ScalingPlot, SuccessPlot, TimesPlot
from nlpik.reports.plots.convergence import on_time_grid


@pytest.fixture(scope="module")
def results():
    return synthetic_results(dofs=(7, 14, 28), n_targets=10, seed=1)


def labelled_with_units(fig) -> None:
    """Every drawn axis has an x label and a y label ending in a [unit] (its own or, for a shared
    y axis, a sibling's)."""
    for ax in fig.axes:
        if ax.get_visible() and ax.has_data():
            ylabels = [
                a.get_ylabel() for a in ax.get_shared_y_axes().get_siblings(ax) if a.get_ylabel()
            ]
            assert ylabels, "y axis unlabelled"
            assert all("[" in y and y.endswith("]") for y in ylabels), ylabels
            assert ax.get_xlabel(), "x axis unlabelled"


def test_success_bars_and_whiskers_match_counts_and_scipy_wilson(results):
    fig = SuccessPlot().plot(results)
    labelled_with_units(fig)
    ax = fig.axes[0]
    bars = {c.get_label(): c for c in ax.containers if isinstance(c, BarContainer)}
    errs = [c for c in ax.containers if isinstance(c, ErrorbarContainer)]
    assert sorted(bars) == sorted(SOLVERS)
    figures = ["chain-7", "chain-14", "chain-28"]  # ordered by DoF
    assert [t.get_text() for t in ax.get_xticklabels()] == figures
    for (label, bc), ec in zip(sorted(bars.items()), errs, strict=True):
        segs = ec.lines[2][0].get_segments()
        for fig_label, patch, seg in zip(figures, bc.patches, segs, strict=True):
            sub = results[(results.figure == fig_label) & (results.solver_label == label)]
            k, n = int(sub.success.sum()), len(sub)
            assert patch.get_height() == pytest.approx(100 * k / n)
            ci = binomtest(k, n).proportion_ci(method="wilson")
            assert sorted([seg[0][1], seg[1][1]]) == pytest.approx(
                [100 * ci.low, 100 * ci.high], abs=1e-9
            )


def test_times_plot_marks_every_failure_with_a_red_cross(results):
    fig = TimesPlot().plot(results)
    labelled_with_units(fig)
    for ax, figure in zip(fig.axes, ["chain-7", "chain-14", "chain-28"], strict=True):
        assert ax.get_title() == figure and ax.get_yscale() == "log"
        crosses = sum(len(ln.get_xdata()) for ln in ax.lines if ln.get_marker() == "x")
        dots = sum(len(ln.get_xdata()) for ln in ax.lines if ln.get_marker() == ".")
        sub = results[results.figure == figure]
        assert crosses == int((~sub.success).sum()) and dots == int(sub.success.sum())
        ys = np.concatenate([ln.get_ydata() for ln in ax.lines if ln.get_marker() == "x"] or [[]])
        np.testing.assert_allclose(np.sort(ys), np.sort(sub.loc[~sub.success, "solve_time"]))


def test_times_plot_leaves_out_solves_that_never_ran_and_says_so(results):
    df = results.copy()
    first_failure = df.index[~df.success][0]
    df.loc[first_failure, "solve_time"] = np.nan
    fig = TimesPlot().plot(df)
    crosses = sum(
        len(ln.get_xdata()) for ax in fig.axes for ln in ax.lines if ln.get_marker() == "x"
    )
    assert crosses == int((~df.success).sum()) - 1
    assert "1 solve(s) have no time" in TimesPlot().caption(df)


def test_profile_ends_at_each_solvers_success_rate(results):
    plot = ProfilePlot()
    assert plot.skip_reason(results) is None
    fig = plot.plot(results)
    labelled_with_units(fig)
    ax = fig.axes[0]
    assert ax.get_xscale() == "log"
    lines = {ln.get_label(): ln for ln in ax.lines}
    for label in SOLVERS:
        y = lines[label].get_ydata()
        assert y[-1] == pytest.approx(results[results.solver_label == label].success.mean())
        assert np.all(np.diff(y) >= 0)
    # at tau = 1 the shares of problems on which each solver is (one of) the fastest sum to at least
    # the share solved
    at1 = sum(lines[s].get_ydata()[0] for s in SOLVERS)
    keys = ["figure", "target"]
    solved_by_any = results.groupby(keys).success.any().mean()
    assert at1 >= solved_by_any - 1e-12


def test_profile_is_skipped_for_a_single_solver(results):
    reason = ProfilePlot().skip_reason(results[results.solver_label == "ipopt"])
    assert reason and "only one" in reason


def test_scaling_slopes_in_the_legend_are_the_exponents_of_the_data(results):
    exact = results.copy()
    exact["success"] = True
    ks = {}
    for label, (_, c, k, _, _) in SOLVERS.items():
        m = exact.solver_label == label
        exact.loc[m, "solve_time"] = c * exact.loc[m, "dof"].astype(float) ** k
        ks[label] = k
    fig = ScalingPlot().plot(exact)
    labelled_with_units(fig)
    ax = fig.axes[0]
    assert (ax.get_xscale(), ax.get_yscale()) == ("log", "log")
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    for label, k in ks.items():
        assert f"{label} (slope {k:.2f})" in texts
    dashed = [ln for ln in ax.lines if ln.get_linestyle() == "--"]
    assert len(dashed) == len(SOLVERS)
    for ln in dashed:  # each fitted line is some c·dof^k of the data: slope on the logs
        x, y = ln.get_xdata(), ln.get_ydata()
        slope = np.log(y[-1] / y[0]) / np.log(x[-1] / x[0])
        assert any(slope == pytest.approx(k, abs=1e-9) for k in ks.values())


def test_scaling_is_skipped_for_a_single_dof(results):
    reason = ScalingPlot().skip_reason(results[results.dof == 14])
    assert reason and "single DoF (14)" in reason


def hand_history() -> pd.DataFrame:
    """Case a: f = 1, 0.1, 0.01 at t = 0, 1, 2 ms; case b: f = 1, 0.5, 0 (an exact zero)
    at t = 0, 3, 4 ms."""
    rows = []
    for case, fs, ts in (
        ("a", [1, 0.1, 0.01], [0, 1e-3, 2e-3]),
        ("b", [1, 0.5, 0.0], [0, 3e-3, 4e-3]),
    ):
        for i, (f, t) in enumerate(zip(fs, ts, strict=True)):
            rows.append(
                {
                    "case_id": case,
                    "figure": "chain-2",
                    "solver_label": "S",
                    "iteration": i,
                    "elapsed": t,
                    "objective": f,
                    "err_position": np.nan,
                    "err_orientation": np.nan,
                }
            )
    return pd.DataFrame(rows)


def test_convergence_medians_by_hand_with_zero_clipped_at_the_floor():
    h = hand_history()
    plot = ConvergencePlot(floor=1e-16)
    assert plot.skip_reason(h) is None
    fig = plot.plot(h)
    labelled_with_units(fig)
    assert len(fig.axes) == 2  # only the objective has values: one row, iteration and time
    by_it, by_time = fig.axes
    line = by_it.lines[0]
    np.testing.assert_allclose(line.get_xdata(), [0, 1, 2])
    np.testing.assert_allclose(line.get_ydata(), [1.0, (0.1 + 0.5) / 2, (0.01 + 1e-16) / 2])
    t, y = by_time.lines[0].get_xdata(), by_time.lines[0].get_ydata()
    # at 2.5 ms: a holds 0.01, b holds 1 (its t=0 value) -> median 0.505;
    # after 4 ms: (0.01 + 1e-16) / 2
    i = np.searchsorted(t, 2.5e-3)
    assert y[i] == pytest.approx((0.01 + 1.0) / 2)
    assert y[-1] == pytest.approx((0.01 + 1e-16) / 2)
    assert by_it.get_yscale() == "log" and by_time.get_xscale() == "log"
    cap = plot.caption(h)
    assert "1e-16" in cap and "1 value(s)" in cap


def test_time_grid_holds_the_first_value_before_the_first_record_and_the_last_after():
    h = pd.DataFrame(
        {
            "case_id": ["late", "late", "early"],
            "elapsed": [2.0, 3.0, 0.5],
            "objective": [1.0, 0.5, 0.1],
        }
    )
    v = on_time_grid(h, "objective", np.array([1.0, 2.5, 4.0]))
    np.testing.assert_array_equal(v, [[0.1, 0.1, 0.1], [1.0, 1.0, 0.5]])  # rows sorted by case_id


def test_convergence_on_synthetic_history_draws_three_rows_and_is_skipped_without_history(results):
    h = synthetic_history(results[results.figure == "chain-7"])
    fig = ConvergencePlot().plot(h)
    assert len(fig.axes) == 6
    assert [ax.get_ylabel() for ax in fig.axes[::2]] == [
        "objective f [-]",
        "position error [m]",
        "orientation error [rad]",
    ]
    assert len(fig.axes[0].lines) == len(SOLVERS)
    reason = ConvergencePlot().skip_reason(None)
    assert reason and "history" in reason


# ---- many solvers (a comparison of every back end: 23 labels on 6 figures) -------------------
@pytest.fixture(scope="module")
def many():
    solvers = {
        f"s{i:02d}": (f"s{i:02d}", 1e-4 * (1 + i), 1.0, 0.1 + 0.035 * i, ("max_iter",))
        for i in range(25)
    }
    return synthetic_results(dofs=(7, 14, 28, 50, 90, 100), n_targets=6, solvers=solvers, seed=3)


def test_solver_colors_stay_distinct_beyond_twenty_labels():
    from nlpik.reports.plots.base import solver_colors

    for n in (5, 15, 25, 60):
        colors = solver_colors([f"s{i}" for i in range(n)])
        assert len(set(colors.values())) == n


def test_success_plot_of_many_solvers_is_a_heatmap_of_the_counted_rates(many):
    plot = SuccessPlot()
    fig = plot.plot(many)
    w, h = fig.get_size_inches()
    assert w < 12 and h < 10  # grouped bars would be 1.2 + 0.45 * 150 = 68.7 in wide
    ax = fig.axes[0]
    (image,) = ax.get_images()
    figures = ["chain-7", "chain-14", "chain-28", "chain-50", "chain-90", "chain-100"]
    labels = sorted(many.solver_label.unique())
    assert [t.get_text() for t in ax.get_xticklabels()] == figures
    assert [t.get_text() for t in ax.get_yticklabels()] == labels
    counted = many.groupby(["solver_label", "figure"]).success.agg(["sum", "size"])
    data = np.asarray(image.get_array())
    texts = {
        (round(t.get_position()[1]), round(t.get_position()[0])): t.get_text() for t in ax.texts
    }
    for i, lab in enumerate(labels):
        for j, f in enumerate(figures):
            k, n = counted.loc[(lab, f)]
            assert data[i, j] == pytest.approx(100 * k / n)
            assert texts[(i, j)] == f"{k}/{n}"
    assert "too many solver × figure pairs" in plot.caption(many)
    assert "whiskers" not in plot.caption(many)


def test_times_plot_of_many_solvers_stacks_its_panels(many):
    from nlpik.reports.plots.times import MAX_WIDTH

    fig = TimesPlot().plot(many)
    assert fig.get_size_inches()[0] <= MAX_WIDTH
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title() for ax in visible] == [
        "chain-7",
        "chain-14",
        "chain-28",
        "chain-50",
        "chain-90",
        "chain-100",
    ]


def test_profile_legend_of_many_solvers_is_outside_the_axes(many):
    fig = ProfilePlot().plot(many)
    assert all(ax.get_legend() is None for ax in fig.axes)
    (legend,) = fig.legends
    assert len(legend.get_texts()) == 25


def test_convergence_of_many_solvers_is_one_panel_per_solver_with_the_others_in_grey(many):
    hist = synthetic_history(many[many.figure == "chain-7"])
    labels = sorted(hist.solver_label.unique())
    fig = ConvergencePlot().plot(hist)
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title().split(" (n=")[0] for ax in visible] == labels
    for ax, lab in zip(visible, labels, strict=True):
        assert ax.get_legend() is None
        grey = [ln for ln in ax.get_lines() if ln.get_color() == "0.8"]
        own = [ln for ln in ax.get_lines() if ln.get_color() != "0.8"]
        assert len(grey) == len(labels) - 1 and len(own) == 1
        # the highlighted line is this solver's median objective at the end (all solves stopped)
        final = hist[hist.solver_label == lab].groupby("case_id")["objective"].last()
        assert own[0].get_ydata()[-1] == pytest.approx(max(final.median(), 1e-16), rel=1e-9)


def test_convergence_of_a_few_solvers_keeps_its_legend_off_the_data_and_dashes_wrappers(tmp_path):
    from report_fixtures import synthetic_results

    solvers = {
        "ipopt": ("ipopt", 2e-4, 1.5, 0.9, ("max_iter",)),
        "restarts-ipopt": ("restarts", 2e-4, 1.5, 0.95, ("time_limit",)),
    }
    hist = synthetic_history(synthetic_results((7,), 6, solvers=solvers))
    fig = ConvergencePlot().plot(hist)
    assert all(ax.get_legend() is None for ax in fig.axes)
    (legend,) = fig.legends
    ax0 = fig.axes[0]
    fig.canvas.draw()
    # beside, not over, the panels
    assert legend.get_window_extent().x0 >= ax0.get_window_extent().x1
    styles = {ln.get_label().split(" (n=")[0]: ln.get_linestyle() for ln in ax0.get_lines()}
    assert styles == {"ipopt": "-", "restarts-ipopt": "--"}


def test_scaling_plot_of_many_solvers_stacks_its_panels_with_the_slopes_beside_them(many):
    fig = ScalingPlot().plot(many)
    axes = [ax for ax in fig.axes if ax.has_data()]
    # one above the other
    assert len(axes) == 2 and axes[0].get_position().y0 > axes[1].get_position().y1
    for ax in axes:
        texts = [t.get_text() for t in ax.get_legend().get_texts()]
        assert len(texts) == 25 and all("(slope " in t for t in texts)
        # right of the axes
        assert ax.get_legend().get_bbox_to_anchor().x0 > ax.get_window_extent().x1


def test_profile_is_skipped_when_no_solve_succeeded(results):
    reason = ProfilePlot().skip_reason(results.assign(success=False))
    assert reason and "no solve succeeded" in reason


def test_dof_ticks_leave_out_labels_that_would_overlap():
    from matplotlib.figure import Figure

    from nlpik.reports.plots.scaling import dof_ticks

    ax = Figure().add_subplot()
    dof_ticks(ax, [7, 30, 50, 90, 96, 100])
    assert list(ax.get_xticks()) == [7, 30, 50, 100]
    dof_ticks(ax, [10, 30, 100, 300, 1000])
    assert list(ax.get_xticks()) == [10, 30, 100, 300, 1000]
