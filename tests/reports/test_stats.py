"""Report statistics against independent answers: scipy's Wilson interval, hand-computed shifted
geometric means, a performance profile worked out by hand, exact power laws."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy.stats import binomtest

from nlpik.reports.stats import (
    clip_floor,
    fit_power_law,
    performance_profile,
    performance_ratios,
    shifted_geometric_mean,
    wilson_interval,
)


@pytest.mark.parametrize(
    "k,n", [(0, 1), (1, 1), (0, 10), (3, 10), (10, 10), (17, 40), (499, 1000), (1, 3)]
)
@pytest.mark.parametrize("confidence", [0.95, 0.9])
def test_wilson_interval_matches_scipy_binomtest(k, n, confidence):
    ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
    lo, hi = wilson_interval(k, n, confidence)
    assert lo == pytest.approx(ci.low, abs=1e-12)
    assert hi == pytest.approx(ci.high, abs=1e-12)


def test_wilson_interval_closed_form_for_half_of_four():
    # k=2, n=4: centre 1/2, half-width z/(1+z²/4)·√(1/16 + z²/64) with z = 1.959963984540054
    z = 1.959963984540054
    half = z / (1 + z * z / 4) * math.sqrt(1 / 16 + z * z / 64)
    assert wilson_interval(2, 4) == pytest.approx((0.5 - half, 0.5 + half), abs=1e-12)


def test_wilson_interval_of_no_trials_is_nan_and_bad_counts_raise():
    assert all(math.isnan(v) for v in wilson_interval(0, 0))
    with pytest.raises(ValueError):
        wilson_interval(5, 4)


def test_shifted_geometric_mean_by_hand():
    # exp(mean(log(v + 1))) - 1 with v = 1, 2, 4  ->  cube root of 2·3·5, minus one
    assert shifted_geometric_mean([1.0, 2.0, 4.0], shift=1.0) == pytest.approx(
        30 ** (1 / 3) - 1, rel=1e-12
    )
    assert shifted_geometric_mean([1.0, 2.0, 4.0], shift=0.0) == pytest.approx(2.0, rel=1e-12)
    assert shifted_geometric_mean([0.001, 0.1], 0.01) == pytest.approx(
        math.sqrt(0.011 * 0.11) - 0.01, rel=1e-12
    )


def test_shifted_geometric_mean_refuses_nan_and_negative():
    with pytest.raises(ValueError):
        shifted_geometric_mean([1.0, float("nan")], 0.01)
    with pytest.raises(ValueError):
        shifted_geometric_mean([-1.0], 0.01)


def _rows(problem: int, solver: str, t: float, ok: bool) -> dict:
    return {
        "figure": "chain-3",
        "goal_set": "g",
        "target": problem,
        "start": "rest",
        "repetition": 0,
        "solver_label": solver,
        "solve_time": t,
        "success": ok,
    }


def hand_example() -> pd.DataFrame:
    """Four problems, solvers A and B (and C on problem 0 only):
    p0: A 1 s, B 2 s, C 8 s   p1: A fails, B 2 s   p2: A 3 s, B 1 s   p3: both fail."""
    rows = [
        _rows(0, "A", 1.0, True),
        _rows(0, "B", 2.0, True),
        _rows(0, "C", 8.0, True),
        _rows(1, "A", 4.0, False),
        _rows(1, "B", 2.0, True),
        _rows(2, "A", 3.0, True),
        _rows(2, "B", 1.0, True),
        _rows(3, "A", 0.5, False),
        _rows(3, "B", 0.5, False),
    ]
    return pd.DataFrame(rows)


def test_performance_ratios_on_a_hand_example():
    r = performance_ratios(hand_example())
    inf = np.inf
    expected = np.array([[1.0, 2.0, 8.0], [inf, 1.0, inf], [3.0, 1.0, inf], [inf, inf, inf]])
    np.testing.assert_array_equal(r[["A", "B", "C"]].to_numpy(), expected)


def test_performance_profile_on_a_hand_example():
    rho = performance_profile(performance_ratios(hand_example()), [1.0, 1.5, 2.0, 3.0, 8.0, 1e9])
    np.testing.assert_allclose(rho["A"], [1 / 4, 1 / 4, 1 / 4, 2 / 4, 2 / 4, 2 / 4])
    np.testing.assert_allclose(rho["B"], [2 / 4, 2 / 4, 3 / 4, 3 / 4, 3 / 4, 3 / 4])
    np.testing.assert_allclose(rho["C"], [0, 0, 0, 0, 1 / 4, 1 / 4])


def test_profile_at_infinity_is_the_success_rate_over_problems():
    rng = np.random.default_rng(3)
    rows = [
        _rows(p, s, float(rng.uniform(0.1, 1)), bool(rng.random() < 0.7))
        for p in range(50)
        for s in "XYZ"
    ]
    df = pd.DataFrame(rows)
    rho = performance_profile(performance_ratios(df), [1e12])
    for s in "XYZ":
        assert rho[s].iloc[0] == pytest.approx(df[df.solver_label == s]["success"].mean())


@pytest.mark.parametrize("k,c", [(1.0, 1e-4), (2.0, 3e-6), (0.5, 0.2), (2.7, 1e-7)])
def test_power_law_fit_recovers_the_exponent(k, c):
    dof = np.array([7, 14, 28, 56, 112, 1000])
    kk, cc = fit_power_law(dof, c * dof**k)
    assert kk == pytest.approx(k, abs=1e-10)
    assert cc == pytest.approx(c, rel=1e-8)


def test_power_law_fit_with_noise_is_close_and_needs_two_sizes():
    rng = np.random.default_rng(0)
    dof = np.repeat([10, 20, 40, 80, 160], 40)
    t = 1e-5 * dof**1.5 * np.exp(0.05 * rng.standard_normal(dof.size))
    assert fit_power_law(dof, t)[0] == pytest.approx(1.5, abs=0.03)
    with pytest.raises(ValueError):
        fit_power_law([7, 7, 7], [1.0, 2.0, 3.0])


def test_clip_floor_counts_values_below_it_and_keeps_nan():
    v, n = clip_floor([0.0, 1e-20, 1e-3, np.nan, -1.0], 1e-16)
    assert n == 3
    np.testing.assert_array_equal(v[:3], [1e-16, 1e-16, 1e-3])
    assert np.isnan(v[3]) and v[4] == 1e-16
