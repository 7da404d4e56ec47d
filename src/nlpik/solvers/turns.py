"""The exact one-coordinate optimum the geometric baselines (CCD, FABRIK) take: the best turn
of points about an axis toward their targets, clamped to a joint's limits; and the position
targets they chase."""

from __future__ import annotations

import math

import numpy as np

from nlpik.problem.problem import Problem


def position_targets(problem: Problem, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(targets (3, G), weights (G,)) of the soft position goals at parameters p, in the order of
    ``problem.goals``."""
    targets, weights = [], []
    for goal, hard in problem.goals_at(p):
        if not hard:
            targets.append(goal.target)
            weights.append(goal.weight)
    return np.array(targets, dtype=float).T.reshape(3, -1), np.array(weights)


def turn_terms(p, t, o, n) -> tuple:
    """The terms of the best turn about the axis through ``o`` along unit ``n``, for points ``p``
    that turn and their targets ``t``; with arms a = p − o, b = t − o:
    (n·(a×b), a·b − (n·a)(n·b), |a||b|), to be summed with the points' weights.

    Written on components, so it takes one point as floats (``p = [x, y, z]``) or many as arrays
    (``p`` of shape (3, K)); the terms come back per point.
    """
    o0, o1, o2 = o[0], o[1], o[2]
    a0, a1, a2 = p[0] - o0, p[1] - o1, p[2] - o2
    b0, b1, b2 = t[0] - o0, t[1] - o1, t[2] - o2
    n0, n1, n2 = n[0], n[1], n[2]
    triple = n0 * (a1 * b2 - a2 * b1) + n1 * (a2 * b0 - a0 * b2) + n2 * (a0 * b1 - a1 * b0)
    dots = (
        a0 * b0 + a1 * b1 + a2 * b2 - (n0 * a0 + n1 * a1 + n2 * a2) * (n0 * b0 + n1 * b1 + n2 * b2)
    )
    return triple, dots, ((a0 * a0 + a1 * a1 + a2 * a2) * (b0 * b0 + b1 * b1 + b2 * b2)) ** 0.5


#: Below this fraction of Σ w|a||b|, the turn's objective A cos(φ − φ*) is flat to round-off.
FLAT_TURN = 1e-9


def turn_angle(num: float, den: float, scale: float) -> float:
    """φ* = atan2(num, den) of the weighted sums of :func:`turn_terms`: the turn that minimises
    Σ wᵢ|R(φ)aᵢ − bᵢ|² (the objective is −2 A cos(φ − φ*) + const, A = hypot(num, den)).

    The joint is left as it is (0) where the objective is flat: A ≤ :data:`FLAT_TURN` · ``scale``
    (``scale`` = Σ w|a||b|) — every arm on the axis, where atan2 of round-off would pick an
    arbitrary turn — or where the sums are not finite (overflowed arms, seen in FABRIK on 300+
    joint chains)."""
    if not (math.isfinite(num) and math.isfinite(den)) or math.hypot(num, den) <= FLAT_TURN * scale:
        return 0.0
    return math.atan2(num, den)


def best_turn(a: np.ndarray, b: np.ndarray, w: np.ndarray, axis: np.ndarray) -> float:
    """The angle about ``axis`` that minimises Σ wᵢ|R(φ)aᵢ − bᵢ|² for arms a, b of shape (3, K)
    from a point on the axis."""
    triple, dots, scale = turn_terms(a, b, (0.0, 0.0, 0.0), axis)
    return turn_angle(float(np.dot(w, triple)), float(np.dot(w, dots)), float(np.dot(w, scale)))


def clamp_turn(phi: float, lo: float, hi: float) -> float:
    """The best feasible change δ ∈ [lo, hi] for an objective A cos(δ − φ) + c (A ≥ 0): the copy
    of φ (mod 2π) inside the interval nearest 0, else the end with the larger cos(δ − φ)."""
    k0 = math.ceil((lo - phi) / (2 * math.pi))
    k1 = math.floor((hi - phi) / (2 * math.pi))
    if k0 <= k1:
        cands = [phi + 2 * math.pi * k for k in range(k0, min(k1, k0 + 2) + 1)]
        if k1 - k0 > 2:
            k = round(-phi / (2 * math.pi))
            cands.append(phi + 2 * math.pi * min(max(k, k0), k1))
        return min(cands, key=abs)
    return lo if math.cos(lo - phi) >= math.cos(hi - phi) else hi
