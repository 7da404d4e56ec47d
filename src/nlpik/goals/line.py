"""Line goal: the site's origin lies on the line through ``point`` along ``direction``.

r = (I − u uᵀ)(p − a), the component of p − a perpendicular to the unit direction u.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from nlpik.goals import verdict
from nlpik.goals.base import Goal, check_site, check_unit, check_vec, check_weight, norm_within
from nlpik.goals.marker import Marker, segments, sphere
from nlpik.goals.registry import register_goal


@register_goal
@dataclass(frozen=True)
class LineGoal(Goal):
    """Keep ``site`` on a line [m]; ``direction`` need not be unit length (it is normalised)."""

    site: str
    point: tuple[float, float, float]
    direction: tuple[float, float, float]
    weight: float = 1.0

    value_fields = (("point", 3), ("direction", 3))

    kind = "line"
    inline = "line:SITE:px,py,pz:dx,dy,dz"

    def __post_init__(self) -> None:
        object.__setattr__(self, "site", check_site("line goal", self.site))
        object.__setattr__(self, "point", check_vec(self.name, "point", self.point, 3))
        object.__setattr__(self, "direction", check_unit(self.name, "direction", self.direction))
        object.__setattr__(self, "weight", check_weight(self.name, self.weight))

    def residual(self, ctx, v):
        """The site's offset from the line, perpendicular to it (3 rows) [m]."""
        _, p = ctx.frame(self.site)
        d = p - v[0:3]
        u = v[3:6]
        return d - u * ca.dot(u, d)

    def certificate(self, r, v, w, tol):
        """The distance is the norm of the residual."""
        return verdict.distance(r, w, tol["distance"])

    def constraint(self, ctx, v, tol):
        """The distance from the line within tol.

        With tol > 0 one norm row (:func:`~nlpik.goals.base.norm_within`); with tol = 0 the two
        equalities e₁·(p − a) = e₂·(p − a) = 0, with (e₁, e₂) perpendicular to u (the residual's
        three rows as equalities are redundant: always perpendicular to u, rank 2).
        """
        if tol > 0:
            return norm_within(self.residual(ctx, v), tol)
        _, p = ctx.frame(self.site)
        d = p - v[0:3]
        e1, e2 = _perpendicular_pair_sym(v[3:6])
        return ca.vertcat(ca.dot(e1, d), ca.dot(e2, d)), np.zeros(2), np.zeros(2)

    def errors(self, R, p, q):
        """The distance [m] from the site to the line."""
        d = p - np.asarray(self.point)
        u = np.asarray(self.direction)
        return {"distance": float(np.linalg.norm(d - u * (u @ d)))}

    def errors_many(self, R, p, q):
        """:meth:`errors` at n frames."""
        d = p - np.asarray(self.point)
        u = np.asarray(self.direction)
        return {"distance": np.linalg.norm(d - np.outer(d @ u, u), axis=1)}

    def marker(self, view):
        """The line (a long segment through the site's foot point), a dot at its point, and the
        site's offset from it."""
        _, p = view.frame(self.site)
        a, u = np.asarray(self.point), np.asarray(self.direction)
        foot = a + u * (u @ (p - a))
        L = view.size
        return Marker(
            (
                sphere("point", a, 0.6 * view.radius),
                segments("line", foot - L * u, foot + L * u),
                segments("error", p, foot, width=2.0),
            ),
            foot,
        )

    def handle(self):
        """The line's point."""
        return np.asarray(self.point, dtype=float)

    def moved(self, shift):
        """The line moved by ``shift`` (its direction kept)."""
        return replace(self, point=tuple(np.add(self.point, shift)))

    @classmethod
    def reachable(cls, figure, site, R, p, rng, weight=1.0, **options):
        """A line of random direction through the site, its point up to 0.5 m along it."""
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        return cls(site, tuple(p + rng.uniform(-0.5, 0.5) * u), tuple(u), weight)

    def beyond(self, base, far, d, rng):
        """Through ``far``, perpendicular to d: its nearest point to the base is ``far``."""
        u = np.cross(d, rng.normal(size=3))
        return LineGoal(self.site, tuple(far), tuple(u / np.linalg.norm(u)), self.weight)


def _perpendicular_pair_sym(u):
    """An orthonormal pair perpendicular to the unit (parameter) vector u, branch-free but for the
    sign of u_z (Duff et al., "Building an orthonormal basis, revisited", JCGT 2017)."""
    s = ca.if_else(u[2] >= 0, 1.0, -1.0)
    a = -1.0 / (s + u[2])
    b = u[0] * u[1] * a
    e1 = ca.vertcat(1.0 + s * u[0] * u[0] * a, s * b, -s * u[0])
    e2 = ca.vertcat(b, s + u[1] * u[1] * a, -u[1])
    return e1, e2
