"""Position goal: P = |p_goal − r|², the site's origin at a point."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from nlpik.goals import verdict
from nlpik.goals.base import Goal, check_site, check_vec, check_weight, norm_within
from nlpik.goals.marker import Marker, segments, sphere
from nlpik.goals.registry import register_goal


@register_goal
@dataclass(frozen=True)
class PositionGoal(Goal):
    """Put ``site``'s origin at ``target`` [m].  Residual r = p_goal − p (3)."""

    site: str
    target: tuple[float, float, float]
    weight: float = 1.0

    value_fields = (("target", 3),)

    kind = "position"
    inline = "position:SITE:x,y,z"

    def __post_init__(self) -> None:
        object.__setattr__(self, "site", check_site("position goal", self.site))
        object.__setattr__(self, "target", check_vec(self.name, "target", self.target, 3))
        object.__setattr__(self, "weight", check_weight(self.name, self.weight))

    def residual(self, ctx, v):
        """The residual r = p_goal − p [m]."""
        _, p = ctx.frame(self.site)
        return v[0:3] - p

    def constraint(self, ctx, v, tol):
        """|p_goal − p| ≤ tol (:func:`~nlpik.goals.base.norm_within`): the error judged."""
        return norm_within(self.residual(ctx, v), tol)

    def certificate(self, r, v, w, tol):
        """The position error is the norm of the residual."""
        return verdict.distance(r, w, tol["position"])

    def errors(self, R, p, q):
        """The position error |p_goal − p| [m]."""
        return {"position": math.dist(self.target, p)}

    def errors_many(self, R, p, q):
        """:meth:`errors` at n frames."""
        return {"position": np.linalg.norm(p - np.asarray(self.target), axis=1)}

    def marker(self, view):
        """A sphere at the target and the error segment from the site to it."""
        _, p = view.frame(self.site)
        t = np.asarray(self.target)
        return Marker((sphere("target", t, view.radius), segments("error", p, t)), t)

    def handle(self):
        """The target."""
        return np.asarray(self.target, dtype=float)

    def moved(self, shift):
        """The target moved by ``shift``."""
        return replace(self, target=tuple(np.add(self.target, shift)))

    def errors_rows(self, values, R, p, q):
        """:meth:`errors` at n frames, each against its own target (values (n, 3))."""
        return {"position": np.linalg.norm(p - values[:, 0:3], axis=1)}

    @classmethod
    def reachable(cls, figure, site, R, p, rng, weight=1.0, **options):
        """The site's position p itself."""
        return cls(site, tuple(p), weight)

    def beyond(self, base, far, d, rng):
        """The target moved to ``far``."""
        return PositionGoal(self.site, tuple(far), self.weight)
