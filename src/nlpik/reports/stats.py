"""Statistics for benchmark reports: Wilson intervals, shifted geometric means, Dolan–Moré
performance profiles and power-law fits.  Plain numpy; no plotting here.
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np
import pandas as pd

from nlpik.experiments.problems import PROBLEM_KEYS, check_one_row_per_problem, problem_keys

__all__ = [
    "PROBLEM_KEYS",
    "clip_floor",
    "fit_power_law",
    "performance_profile",
    "performance_ratios",
    "shifted_geometric_mean",
    "wilson_interval",
]


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion ``successes / n``.

    With p̂ = k/n and z the two-sided normal quantile,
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


def shifted_geometric_mean(values, shift: float = 0.010) -> float:
    """exp(mean(log(v + shift))) − shift, as in qpbenchmark's ``shgeom``.

    Args:
        values: non-negative numbers (times [s]); NaN is an error, not silently dropped.
        shift: added before the logarithm [same unit as ``values``]; damps small outliers.
    """
    v = np.asarray(values, dtype=float).ravel()
    if v.size == 0:
        return math.nan
    if not np.all(np.isfinite(v)) or np.any(v < 0):
        raise ValueError("shifted geometric mean needs finite, non-negative values")
    if shift < 0:
        raise ValueError(f"shift must be >= 0; got {shift}")
    return float(np.exp(np.mean(np.log(v + shift))) - shift)


def performance_ratios(
    results: pd.DataFrame,
    solver_col: str = "solver_label",
    time_col: str = "solve_time",
    floor: float = 1e-9,
) -> pd.DataFrame:
    """Dolan–Moré performance ratios r[p, s] = t[p, s] / min_s t[p, s].

    A problem is a case without its solver (:data:`~nlpik.experiments.problems.PROBLEM_KEYS`:
    figure, goal set, target, start and its seed, repetition), so each (problem, solver) has one
    row; two rows that share both are an error, never merged.  A failed solve (``success``
    false) — and a solver with no row for a problem — counts as t = ∞, so its ratio is ∞; a
    problem no solver solved has ∞ for every solver.  Times below ``floor`` [s] are raised to it
    so a zero timer reading cannot divide by zero.

    Returns:
        DataFrame indexed by problem (MultiIndex of the problem keys), one column per solver.
    """
    keys = problem_keys(results)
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
        index=keys, columns=solver_col, values="_t", aggfunc="first", observed=True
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
    """ρ_s(τ) = fraction of problems with r[p, s] ≤ τ, for each solver column and each τ.

    Returns:
        DataFrame indexed by τ, one column per solver, values in [0, 1].
    """
    taus = np.asarray(taus, dtype=float).ravel()
    r = ratios.to_numpy(dtype=float)
    n = r.shape[0]
    rho = np.full((taus.size, r.shape[1]), np.nan)
    if n:
        for j in range(
            r.shape[1]
        ):  # count of r <= tau by bisection: O((n + taus) log n) memory-light
            rho[:, j] = np.searchsorted(np.sort(r[:, j]), taus, side="right") / n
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
