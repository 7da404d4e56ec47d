"""Scaling slopes are fitted only along a family the run sweeps, on successful solves only."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from nlpik.reports.plots import ScalingPlot
from nlpik.reports.plots.scaling import families, scaling_slopes


def rows(
    figure: str,
    dof: int,
    goal_set: str = "reach",
    k: float = 1.5,
    c: float = 1e-5,
    n: int = 6,
    failures: int = 0,
    label: str = "ipopt",
) -> list[dict]:
    """``n`` solves at t = c·dof^k (successes) and ``failures`` more at a 10 s time limit."""
    out = []
    for i in range(n + failures):
        ok = i < n
        out.append(
            {
                "case_id": f"{figure}/{goal_set}/t{i}/rest/{label}/r0",
                "figure": figure,
                "dof": dof,
                "goal_set": goal_set,
                "target": i,
                "start": "rest",
                "solver_label": label,
                "status": "success" if ok else "time_limit",
                "success": ok,
                "solve_time": c * dof**k if ok else 10.0,
                "iterations": 10 if ok else 5000,
            }
        )
    return out


def test_only_sizes_of_one_figure_kind_under_one_goal_set_form_a_family():
    df = pd.DataFrame(
        rows("chain-7", 7)
        + rows("chain-30", 30)
        + rows("arm", 32, "tcp")
        + rows("humanoid-hands", 90, "hands")
        + rows("octopus-8x3", 24, "tips")
        + rows("octopus-8x6", 48, "tips")
        + rows("octopus-4x6", 24, "tips")
        + rows("chain-100", 100, "other")
    )
    fam = families(df)
    assert fam[("chain-7", "reach")] == fam[("chain-30", "reach")]
    assert fam[("octopus-8x3", "tips")] == fam[("octopus-8x6", "tips")] != fam[("chain-7", "reach")]
    assert fam[("octopus-8x3", "tips")].startswith("octopus-8xL")
    for alone in (("arm", "tcp"), ("humanoid-hands", "hands"), ("chain-100", "other")):
        assert alone not in fam  # no second size under its goal set
    # octopus-4x6's only partner (8x6, links fixed) is in the arms-fixed family already: one family
    # each
    assert ("octopus-4x6", "tips") not in fam
    slopes = scaling_slopes(df)
    assert {f for _, f in slopes} == {fam[("chain-7", "reach")], fam[("octopus-8x3", "tips")]}


def test_unrelated_figures_get_no_fit_and_the_chain_family_its_exact_slope():
    df = pd.DataFrame(
        rows("chain-7", 7, k=2.0)
        + rows("chain-28", 28, k=2.0)
        + rows("arm", 32, "tcp", k=0.1)
        + rows("humanoid-hands", 90, "hands", k=0.1)
    )
    ((key, (k, _)),) = scaling_slopes(df).items()
    assert key == ("ipopt", "chain-N") and k == pytest.approx(2.0)
    fig = ScalingPlot().plot(df)
    ax = fig.axes[0]
    (dashed,) = [ln for ln in ax.lines if ln.get_linestyle() == "--"]
    assert dashed.get_xdata().min() == 7 and dashed.get_xdata().max() == 28  # along the chains only
    caption = ScalingPlot().caption(df)
    assert "arm, humanoid-hands" in caption and "no family" in caption


def test_failures_are_left_out_of_the_fit_and_counted():
    df = pd.DataFrame(rows("chain-7", 7, failures=1) + rows("chain-70", 70, failures=8))
    ((_, (k, _)),) = scaling_slopes(df).items()
    assert k == pytest.approx(1.5)  # with the 10 s failures in the medians chain-70's would be 10 s
    per_it = scaling_slopes(df, per_iteration=True)
    assert next(iter(per_it.values()))[0] == pytest.approx(1.5)
    assert "the 9 failed solve(s) of 21 are left out" in ScalingPlot().caption(df)
    with_failures = df.assign(success=True)
    assert next(iter(scaling_slopes(with_failures).values()))[0] != pytest.approx(1.5)


def test_no_success_means_no_scaling_plot():
    df = pd.DataFrame(rows("chain-7", 7, n=0, failures=2) + rows("chain-14", 14, n=0, failures=2))
    assert "no solve succeeded" in ScalingPlot().skip_reason(df)
    assert np.isfinite(df.solve_time).all()
