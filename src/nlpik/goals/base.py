"""The goal contract: a residual r over an end-effector frame, potential P = |r|².

Zhao & Badler pose IK as minimising G(θ) = Σ wᵢ Pᵢ(eᵢ(θ)), each goal pairing an end-effector
site with a potential that measures its distance from the goal.  Here every goal gives a
residual vector r (CasADi expression) with P = |r|², so the same goal serves as a soft term
(wᵢ|rᵢ|² in the objective), as a hard constraint (r = 0 within a tolerance, or a one-sided
inequality), and as least-squares rows for Gauss–Newton style baselines.

Targets are NLP *parameters*: a goal's numeric targets are packed into a vector
(:meth:`Goal.values`) and its residual is written over a symbol of the same length, so one built
problem serves any number of targets.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np

from nlpik.errors import GoalError


class GoalContext:
    """What a goal's residual may use: symbolic site frames and the joint vector."""

    def __init__(self, frame_of, q) -> None:
        self._frame_of = frame_of
        self.q = q

    def frame(self, site: str):
        """(R 3×3, p 3×1) of ``site`` in world coordinates, as expressions of :attr:`q`."""
        return self._frame_of(site)


@dataclass(frozen=True)
class Goal(ABC):
    """Base class of every goal kind.

    Subclasses are frozen dataclasses with ``site`` and ``weight`` fields (posture has no site),
    set ``kind``, and implement :meth:`values`, :meth:`residual` and :meth:`errors`.
    """

    kind: ClassVar[str] = "goal"

    # ---- numeric side ----------------------------------------------------------------------
    @abstractmethod
    def values(self) -> np.ndarray:
        """The goal's target numbers, packed (what becomes NLP parameters)."""

    @abstractmethod
    def residual(self, ctx: GoalContext, v) -> ca.SX:
        """Residual vector r (column) over the packed parameter symbol ``v``; P = |r|²."""

    @abstractmethod
    def errors(self, R: np.ndarray, p: np.ndarray, q: np.ndarray) -> dict[str, float]:
        """Error measures (names of :data:`nlpik.measures.GOAL_MEASURES`) at a numeric frame (R, p)
        and joints q."""

    def constraint(self, ctx: GoalContext, v, tol: float) -> tuple[ca.SX, np.ndarray, np.ndarray]:
        """Hard form: (g, lbg, ubg) with lbg ≤ g ≤ ubg.  Default: every residual entry in [−tol, tol]."""
        r = self.residual(ctx, v)
        n = r.shape[0]
        return r, np.full(n, -tol), np.full(n, tol)

    # ---- identity --------------------------------------------------------------------------
    @property
    def name(self) -> str:
        """``kind:site`` (or the kind alone), used in reports and error tables."""
        site = getattr(self, "site", None)
        return f"{self.kind}:{site}" if site else self.kind

    @property
    def n_values(self) -> int:
        """Length of :meth:`values`."""
        return int(self.values().size)

    def structure(self) -> tuple:
        """What must match for two goals to share one built problem (kind, site, sizes, constants)."""
        return (self.kind, getattr(self, "site", None), self.n_values)

    def with_values(self, values: np.ndarray) -> "Goal":
        """A copy with new packed targets (inverse of :meth:`values`)."""
        raise NotImplementedError(f"{type(self).__name__} cannot be rebuilt from packed values")


# ---- validation helpers shared by the goal kinds -------------------------------------------

def check_weight(goal: str, weight: float) -> float:
    """A finite weight ≥ 0."""
    try:
        w = float(weight)
    except (TypeError, ValueError):
        raise GoalError(f"{goal}: weight must be a number; got {weight!r}") from None
    if not math.isfinite(w) or w < 0:
        raise GoalError(f"{goal}: weight must be finite and >= 0; got {weight!r}")
    return w


def check_vec(goal: str, what: str, value, n: int) -> tuple[float, ...]:
    """A finite vector of length n."""
    try:
        a = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise GoalError(f"{goal}: {what} must be {n} numbers; got {value!r}") from None
    if a.size != n:
        raise GoalError(f"{goal}: {what} must have {n} numbers; got {a.size}")
    if not np.all(np.isfinite(a)):
        raise GoalError(f"{goal}: {what} must be finite; got {a.tolist()}")
    return tuple(float(x) for x in a)


def check_unit(goal: str, what: str, value) -> tuple[float, ...]:
    """A unit 3-vector: any non-zero direction, normalised.

    A vector already unit to round-off is kept bit for bit, so normalising is idempotent and a
    goal rebuilt from its own values (TOML round trip, :meth:`Goal.with_values`) compares equal.
    """
    a = np.asarray(check_vec(goal, what, value, 3))
    n = np.linalg.norm(a)
    if n < 1e-12:
        raise GoalError(f"{goal}: {what} must be a non-zero direction; got {a.tolist()}")
    if abs(n - 1.0) > 1e-12:
        a = a / n
    return tuple(float(x) for x in a)


def check_site(goal: str, site) -> str:
    """A non-empty site name (existence is checked when the problem is built)."""
    if not isinstance(site, str) or not site:
        raise GoalError(f"{goal}: site must be a site name; got {site!r}")
    return site


def safe_norm(v, eps: float = 1e-12):
    """sqrt(|v|² + eps²): a norm whose gradient exists at v = 0."""
    return ca.sqrt(ca.sumsqr(v) + eps * eps)
