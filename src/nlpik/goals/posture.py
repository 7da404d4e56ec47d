"""Posture goal: toward a reference pose, with per-joint weights (the paper's "rigidity").

r = sqrt(k) ⊙ (θ − θ_ref), so P = Σ_j k_j (θ_j − θ_ref,j)².  A stiff joint (large k_j) resists
moving away from its reference.  It has no site and reports no error measure: it is a
preference, not a task that succeeds or fails.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from nlpik.errors import GoalError
from nlpik.goals import verdict
from nlpik.goals.base import Goal, check_weight
from nlpik.goals.registry import register_goal


@register_goal
@dataclass(frozen=True)
class PostureGoal(Goal):
    """Pull θ toward ``reference`` (length dof) with per-coordinate ``stiffness`` k ≥ 0."""

    reference: tuple[float, ...]
    stiffness: tuple[float, ...] | float = 1.0
    weight: float = 1.0

    kind = "posture"
    template_keys = {"stiffness": 1}

    def value_layout(self):
        """(reference, dof) and (stiffness, dof): the packed values."""
        n = len(self.reference)
        return (("reference", n), ("stiffness", n))

    @property
    def site(self) -> None:
        """A posture goal reads no site."""
        return None

    def __post_init__(self) -> None:
        ref = np.asarray(self.reference, dtype=float).reshape(-1)
        if ref.size == 0 or not np.all(np.isfinite(ref)):
            raise GoalError(
                f"posture goal: reference must be a finite joint vector; got {self.reference!r}"
            )
        k = np.broadcast_to(np.asarray(self.stiffness, dtype=float), ref.shape)
        if not np.all(np.isfinite(k)) or np.any(k < 0):
            raise GoalError("posture goal: stiffness must be finite and >= 0 for every joint")
        object.__setattr__(self, "reference", tuple(map(float, ref)))
        object.__setattr__(self, "stiffness", tuple(map(float, k)))
        object.__setattr__(self, "weight", check_weight(self.name, self.weight))

    def residual(self, ctx, v):
        """The residual r = sqrt(k) ⊙ (θ − θ_ref) over the whole joint vector."""
        n = len(self.reference)
        if ctx.q.shape[0] != n:
            raise GoalError(
                f"posture goal: reference has {n} entries but the figure has {ctx.q.shape[0]} DoF"
            )
        return ca.sqrt(v[n : 2 * n]) * (ctx.q - v[0:n])

    def certificate(self, r, v, w, tol):
        """Always met: a posture has no error measure."""
        return ca.SX(verdict.MET)

    def errors(self, R, p, q):
        """No error measures (an empty dict): a posture is a preference, not a task."""
        return {}

    def errors_many(self, R, p, q):
        """No error measures at any frame."""
        return {}

    def check(self, figure):
        """Raise GoalError unless the reference has one entry per coordinate of ``figure``."""
        if len(self.reference) != figure.dof:
            raise GoalError(
                f"posture goal: reference has {len(self.reference)} entries but {figure.name!r} "
                f"has {figure.dof} DoF"
            )

    @classmethod
    def reachable(cls, figure, site, R, p, rng, weight=1.0, stiffness=1.0, **options):
        """Toward the figure's rest pose."""
        return cls(tuple(figure.rest), stiffness, weight)
