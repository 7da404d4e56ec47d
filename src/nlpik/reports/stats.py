"""Statistics for benchmark reports: Wilson intervals, shifted geometric means with the shift
chosen per study from its solve times, Dolan–Moré performance profiles and power-law fits.  Plain
numpy; no plotting here.

The rule for the shift (:func:`study_shift`): 1 % of the 10th percentile of the study's successful
solve times, over every back end.  The shifted geometric mean exists to keep a handful of tiny
times from dominating; a shift much smaller than the solves themselves keeps the ratio of two back
ends' means at the ratio of their times (a back end exactly 3x slower on solves of 0.1-25 ms shows
2.99x with this rule; a fixed 10 ms shift shows 2.5-2.8x).
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np
import pandas as pd

from nlpik.experiments.problems import (
    PROBLEM_KEYS,
    check_one_row_per_problem,
    distinct_keys,
)

__all__ = [
    "PROBLEM_KEYS",
    "SHIFT_FRACTION",
    "SHIFT_QUANTILE",
    "clip_floor",
    "fit_power_law",
    "performance_profile",
    "performance_ratios",
    "shifted_geometric_mean",
    "study_shift",
    "wilson_interval",
]

#: The shift of a study's geometric means is this fraction ...
SHIFT_FRACTION = 0.01
#: ... of this quantile of its successful solve times (:func:`study_shift`).
SHIFT_QUANTILE = 0.10
#: The shift when a study has no positive solve time to take it from [s].
SHIFT_FALLBACK = 1e-6


def wilson_interval(successes: float, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion ``successes / n``.

    ``n`` counts independent trials — distinct problems, not repetitions of one solve — and
    ``successes`` may be fractional: the sum over problems of the share of their repetitions that
    succeeded.  With p̂ = k/n and z the two-sided normal quantile,
    centre = (p̂ + z²/2n) / (1 + z²/n) and half-width = z/(1 + z²/n) · √(p̂(1−p̂)/n + z²/4n²).

    Returns:
        (low, high) in [0, 1]; (nan, nan) when ``n == 0``.
    """
    if n < 0 or successes < 0 or successes > n:
        raise ValueError(f"need 0 <= successes <= n; got successes={successes}, n={n}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1); got {confidence}")
    if n == 0:
        return math.nan, math.nan
    z = NormalDist().inv_cdf(0.5 + confidence / 2.0)
    p = successes / n
    z2n = z * z / n
    centre = (p + z2n / 2.0) / (1.0 + z2n)
    half = z / (1.0 + z2n) * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def shifted_geometric_mean(values, shift: float) -> float:
    """exp(mean(log(v + shift))) − shift, as in qpbenchmark's ``shgeom``.

    Args:
        values: non-negative numbers (times [s]); NaN is an error, not silently dropped.
        shift: added before the logarithm [same unit as ``values``]; damps small outliers.  A
            study's is :func:`study_shift` of its times.
    """
    v = np.asarray(values, dtype=float).ravel()
    if v.size == 0:
        return math.nan
    if not np.all(np.isfinite(v)) or np.any(v < 0):
        raise ValueError("shifted geometric mean needs finite, non-negative values")
    if shift < 0:
        raise ValueError(f"shift must be >= 0; got {shift}")
    return float(np.exp(np.mean(np.log(v + shift))) - shift)


def study_shift(times, success=None) -> float:
    """The shift [s] of a study's shifted geometric means: :data:`SHIFT_FRACTION` of the
    :data:`SHIFT_QUANTILE` quantile of its successful solve times (finite and positive), every back
    end's together; of all its finite positive times when none succeeded, and
    :data:`SHIFT_FALLBACK` when there are none.

    Args:
        times: measured solve times [s].
        success: one flag per time (None: every time counts as a success).
    """
    t = np.asarray(times, dtype=float).ravel()
    ok = np.isfinite(t) & (t > 0)
    if success is not None:
        won = ok & np.asarray(success, dtype=bool).ravel()
        ok = won if won.any() else ok
    if not ok.any():
        return SHIFT_FALLBACK
    return float(SHIFT_FRACTION * np.quantile(t[ok], SHIFT_QUANTILE))


def performance_ratios(
    results: pd.DataFrame,
    solver_col: str = "solver_label",
    time_col: str = "solve_time",
    floor: float = 1e-9,
) -> pd.DataFrame:
    """Dolan–Moré performance ratios r[p, s] = t[p, s] / min_s t[p, s].

    A problem is a case without its solver and its repetition
    (:data:`~nlpik.experiments.problems.DISTINCT_KEYS`: figure, goal set, target, start and its
    seed); t[p, s] is the median over the repetitions of solver s on p, a failed solve (``success``
    false) counting as ∞ — repetitions sharpen the time, they are not further problems.  Two rows
    that share a problem, a solver and a repetition are an error, never merged.  A solver with no
    row for a problem counts as ∞, so its ratio is ∞; a problem no solver solved has ∞ for every
    solver.  Times below ``floor`` [s] are raised to it so a zero timer reading cannot divide by
    zero.

    Returns:
        DataFrame indexed by problem (MultiIndex of the distinct keys), one column per solver.
    """
    keys = distinct_keys(results)
    if not keys:
        raise ValueError(f"results have none of the problem keys {list(PROBLEM_KEYS)}")
    check_one_row_per_problem(results, solver_col)
    t = (
        results[time_col]
        .astype(float)
        .clip(lower=floor)
        .where(results["success"].astype(bool), np.inf)
    )
    frame = results[keys + [solver_col]].assign(_t=t.to_numpy())
    table = frame.pivot_table(
        index=keys, columns=solver_col, values="_t", aggfunc="median", observed=True
    )
    table = table.fillna(np.inf)
    best = table.min(axis=1)
    with np.errstate(invalid="ignore"):
        ratios = table.div(best, axis=0)
    solved = np.broadcast_to(np.isfinite(best.to_numpy())[:, None], ratios.shape)
    ratios = ratios.where(solved, np.inf)
    ratios.columns.name = solver_col
    return ratios


def performance_profile(ratios: pd.DataFrame, taus) -> pd.DataFrame:
    """ρ_s(τ) = fraction of problems with a finite r[p, s] ≤ τ, for each solver column and τ.

    A failure's ratio is ∞ and never counts, not even at τ = ∞, so ρ_s(∞) is the share of the
    problems solver s solved; τ below 1 gives 0 and a NaN ratio counts as a failure.  NaN in
    ``taus`` is an error; without problems every value is NaN.

    Returns:
        DataFrame indexed by τ, one column per solver, values in [0, 1].
    """
    taus = np.asarray(taus, dtype=float).ravel()
    if np.isnan(taus).any():
        raise ValueError("performance_profile: a tau is NaN; give numbers >= 1 (inf allowed)")
    r = ratios.to_numpy(dtype=float)
    n = r.shape[0]
    rho = np.full((taus.size, r.shape[1]), np.nan)
    if n:
        for j in range(r.shape[1]):  # count of finite r <= tau by bisection over the sorted ratios
            col = r[:, j]
            solved = np.sort(col[np.isfinite(col)])
            rho[:, j] = np.searchsorted(solved, taus, side="right") / n
    return pd.DataFrame(rho, index=pd.Index(taus, name="tau"), columns=ratios.columns)


def fit_power_law(x, y) -> tuple[float, float]:
    """Least-squares fit of log y = k·log x + log c (a line on log–log axes).

    Returns:
        (k, c): the slope (exponent) and the prefactor, so that y ≈ c·x^k.
    """
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    x, y = x[ok], y[ok]
    if np.unique(x).size < 2:
        raise ValueError("a power-law fit needs positive y at two or more distinct positive x")
    k, logc = np.polyfit(np.log(x), np.log(y), 1)
    return float(k), float(np.exp(logc))


def clip_floor(values, floor: float = 1e-16) -> tuple[np.ndarray, int]:
    """``values`` with entries below ``floor`` raised to it (for log axes) and how many were raised.

    NaN stays NaN and is not counted.
    """
    v = np.asarray(values, dtype=float)
    low = v < floor
    return np.where(low, floor, v), int(np.count_nonzero(low))
