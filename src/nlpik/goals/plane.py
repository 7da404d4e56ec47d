"""Plane goal: the site's origin lies on the plane through ``point`` with normal n:
r = n·(p − a)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from nlpik.goals import verdict
from nlpik.goals.base import Goal, check_site, check_unit, check_vec, check_weight
from nlpik.goals.marker import Marker, perpendicular, polygon, segments, sphere
from nlpik.goals.registry import register_goal


@dataclass(frozen=True)
class PointNormalGoal(Goal):
    """Base of goals on a plane (``point`` [m], unit ``normal``): the plane and half-space goals.

    Subclasses set ``kind`` and implement ``residual``/``errors`` (and ``constraint`` if one-sided).
    """

    site: str
    point: tuple[float, float, float]
    normal: tuple[float, float, float]
    weight: float = 1.0

    value_fields = (("point", 3), ("normal", 3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "site", check_site(f"{self.kind} goal", self.site))
        object.__setattr__(self, "point", check_vec(self.name, "point", self.point, 3))
        object.__setattr__(self, "normal", check_unit(self.name, "normal", self.normal))
        object.__setattr__(self, "weight", check_weight(self.name, self.weight))

    def signed_distance(self, p: np.ndarray) -> float:
        """n·(p − a) [m] at a numeric position."""
        return float(self.signed_distances(p))

    def signed_distances(self, p: np.ndarray) -> np.ndarray:
        """:meth:`signed_distance` at n positions ``(n, 3)`` (or one, ``(3,)``)."""
        return (np.asarray(p) - np.asarray(self.point)) @ np.asarray(self.normal)

    def anchor(self) -> np.ndarray:
        """The plane's reference point (for the gap between conflicting regions)."""
        return np.asarray(self.point)

    def marker(self, view):
        """A square of the plane around the site's foot point, a dot at the plane's point, and
        the site's offset from the plane."""
        _, p = view.frame(self.site)
        a, n = np.asarray(self.point), np.asarray(self.normal)
        foot = p - n * (n @ (p - a))
        e1, e2 = perpendicular(n)
        h = 0.25 * view.size
        square = [foot + h * (s1 * e1 + s2 * e2) for s1, s2 in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        return Marker(
            (
                sphere("point", a, 0.6 * view.radius),
                polygon("plane", square),
                segments("error", p, foot, width=2.0),
            ),
            foot,
        )

    def handle(self):
        """The plane's point."""
        return np.asarray(self.point, dtype=float)

    def moved(self, shift):
        """The plane moved by ``shift`` (its normal kept)."""
        return replace(self, point=tuple(np.add(self.point, shift)))


@register_goal
@dataclass(frozen=True)
class PlaneGoal(PointNormalGoal):
    """Keep ``site`` on a plane [m]; ``normal`` is normalised."""

    kind = "plane"
    inline = "plane:SITE:px,py,pz:nx,ny,nz"

    def residual(self, ctx, v):
        """The site's signed distance n·(p − a) [m] from the plane."""
        _, p = ctx.frame(self.site)
        return ca.dot(v[3:6], p - v[0:3])

    def certificate(self, r, v, w, tol):
        """The distance is the norm of the residual."""
        return verdict.distance(r, w, tol["distance"])

    def errors(self, R, p, q):
        """The distance [m] from the site to the plane."""
        return {"distance": abs(self.signed_distance(p))}

    def errors_many(self, R, p, q):
        """:meth:`errors` at n frames."""
        return {"distance": np.abs(self.signed_distances(p))}

    @classmethod
    def reachable(cls, figure, site, R, p, rng, weight=1.0, **options):
        """A plane of random normal through the site, its point 0.3 m away within it."""
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        v = np.cross(u, rng.normal(size=3))
        return cls(site, tuple(p + 0.3 * v), tuple(u), weight)

    def beyond(self, base, far, d, rng):
        """The plane through ``far`` with normal d, facing away from the base."""
        return PlaneGoal(self.site, tuple(far), tuple(d), self.weight)

    def conflict(self, other):
        """The parallel plane a gap away (the distance between the two random goals' anchors)."""
        gap = float(np.linalg.norm(other.anchor() - self.anchor()))
        return PlaneGoal(
            self.site,
            tuple(self.anchor() + gap * np.asarray(self.normal)),
            self.normal,
            other.weight,
        )
