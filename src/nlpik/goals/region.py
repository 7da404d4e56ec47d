"""One-sided goals: zero potential inside a region, growing with the distance outside it.

* Half-space {x : n·(x − a) ≤ 0}: r = max(0, n·(p − a)).
* Axis-aligned box [lo, hi]: r = max(0, lo − p) + max(0, p − hi) per axis.

max(0, s)² has a continuous gradient, so P = |r|² is C¹.  As hard goals they become the
inequalities n·(p − a) ≤ tol and, for the box, lo ≤ p ≤ hi (tol = 0) or its distance |r| ≤ tol
(tol > 0, one C¹ row :func:`~nlpik.goals.base.norm_within`; per-axis bands of ±tol would allow
a distance of √3·tol).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from nlpik.errors import GoalError
from nlpik.goals import verdict
from nlpik.goals.base import Goal, check_site, check_vec, check_weight, norm_within
from nlpik.goals.marker import BOX_FACES, Marker, Shape, box_corners, segments
from nlpik.goals.plane import PointNormalGoal
from nlpik.goals.registry import register_goal


@register_goal
@dataclass(frozen=True)
class HalfSpaceGoal(PointNormalGoal):
    """Keep ``site`` on the side of the plane (``point``, ``normal``) that the normal points away
    from."""

    kind = "halfspace"
    inline = "halfspace:SITE:px,py,pz:nx,ny,nz"

    def residual(self, ctx, v):
        """The residual r = max(0, n·(p − a)) [m]: zero inside the half-space."""
        _, p = ctx.frame(self.site)
        return ca.fmax(0, ca.dot(v[3:6], p - v[0:3]))

    def certificate(self, r, v, w, tol):
        """The distance is the norm of the residual."""
        return verdict.distance(r, w, tol["distance"])

    def constraint(self, ctx, v, tol):
        """The one-sided row n·(p − a) ≤ tol."""
        _, p = ctx.frame(self.site)
        return ca.dot(v[3:6], p - v[0:3]), np.array([-np.inf]), np.array([tol])

    def errors(self, R, p, q):
        """The distance [m] by which the site is outside the half-space (0 inside)."""
        return {"distance": max(0.0, self.signed_distance(p))}

    def errors_many(self, R, p, q):
        """:meth:`errors` at n frames."""
        return {"distance": np.maximum(0.0, self.signed_distances(p))}

    def marker(self, view):
        """The plane's marker and an arrow along the normal, pointing to the forbidden side."""
        base = super().marker(view)
        foot = base.anchor
        arrow = segments(
            "normal", foot, foot + 0.12 * view.size * np.asarray(self.normal), width=4.0
        )
        return Marker((*base.shapes, arrow), foot)

    @classmethod
    def reachable(cls, figure, site, R, p, rng, weight=1.0, **options):
        """A half-space of random normal whose boundary is up to 5 cm beyond the site."""
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        return cls(site, tuple(p + rng.uniform(0.0, 0.05) * u), tuple(u), weight)

    def beyond(self, base, far, d, rng):
        """The allowed side {d·(x − far) >= 0}, away from the base."""
        return HalfSpaceGoal(self.site, tuple(far), tuple(-d), self.weight)

    def conflict(self, other):
        """{n·(x − a) <= 0} against {n·(x − a) >= gap}: the opposite half-space a gap away."""
        gap = float(np.linalg.norm(other.anchor() - self.anchor()))
        n = np.asarray(self.normal)
        return HalfSpaceGoal(self.site, tuple(self.anchor() + gap * n), tuple(-n), other.weight)


@register_goal
@dataclass(frozen=True)
class BoxRegionGoal(Goal):
    """Keep ``site`` inside the axis-aligned box [lower, upper] [m]."""

    site: str
    lower: tuple[float, float, float]
    upper: tuple[float, float, float]
    weight: float = 1.0

    value_fields = (("lower", 3), ("upper", 3))

    kind = "box"
    inline = "box:SITE:lx,ly,lz:ux,uy,uz"
    template_keys = {"half_size": 1}

    def __post_init__(self) -> None:
        object.__setattr__(self, "site", check_site("box goal", self.site))
        lo = check_vec(self.name, "lower", self.lower, 3)
        hi = check_vec(self.name, "upper", self.upper, 3)
        if any(a > b for a, b in zip(lo, hi, strict=True)):
            raise GoalError(
                f"{self.name}: lower corner {lo} must be <= upper corner {hi} on every axis"
            )
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "weight", check_weight(self.name, self.weight))

    def residual(self, ctx, v):
        """The residual max(0, lower − p) + max(0, p − upper) per axis [m]: zero inside the box."""
        _, p = ctx.frame(self.site)
        return ca.fmax(0, v[0:3] - p) + ca.fmax(0, p - v[3:6])

    def certificate(self, r, v, w, tol):
        """The distance is the norm of the residual."""
        return verdict.distance(r, w, tol["distance"])

    def constraint(self, ctx, v, tol):
        """Rows lower ≤ p ≤ upper (tol = 0), or the distance outside within tol (one norm row)."""
        if tol > 0:
            return norm_within(self.residual(ctx, v), tol)
        _, p = ctx.frame(self.site)
        return ca.vertcat(p - v[0:3], v[3:6] - p), np.zeros(6), np.full(6, np.inf)

    def errors(self, R, p, q):
        """The distance [m] from the site to the box (0 inside)."""
        out = np.maximum(0, np.asarray(self.lower) - p) + np.maximum(0, p - np.asarray(self.upper))
        return {"distance": float(np.linalg.norm(out))}

    def errors_many(self, R, p, q):
        """:meth:`errors` at n frames."""
        lo, hi = np.asarray(self.lower), np.asarray(self.upper)
        out = np.maximum(0, lo - p) + np.maximum(0, p - hi)
        return {"distance": np.linalg.norm(out, axis=1)}

    def anchor(self) -> np.ndarray:
        """The box's centre (for the gap between conflicting regions)."""
        return (np.asarray(self.lower) + np.asarray(self.upper)) / 2

    def marker(self, view):
        """The box's edges and a faint fill, and the site's offset from the box."""
        _, p = view.frame(self.site)
        corners = box_corners(self.lower, self.upper)
        return Marker(
            (
                Shape("edges", "surface", corners, faces=BOX_FACES, wireframe=True),
                Shape("fill", "surface", corners, faces=BOX_FACES, opacity=0.12),
                segments("error", p, np.clip(p, self.lower, self.upper), width=2.0),
            ),
            np.asarray(self.upper, dtype=float),
        )

    def handle(self):
        """The box's centre."""
        return self.anchor()

    def moved(self, shift):
        """The box moved by ``shift`` (its size kept)."""
        return replace(
            self, lower=tuple(np.add(self.lower, shift)), upper=tuple(np.add(self.upper, shift))
        )

    @classmethod
    def reachable(cls, figure, site, R, p, rng, weight=1.0, half_size=0.05, **options):
        """A cube of half side ``half_size`` [m] around the site, its centre up to that far off."""
        half = float(half_size)
        c = p + rng.uniform(-half, half, 3)
        return cls(site, tuple(c - half), tuple(c + half), weight)

    def beyond(self, base, far, d, rng):
        """The box moved so its nearest corner is at ``far`` or beyond."""
        half = (np.asarray(self.upper) - np.asarray(self.lower)) / 2
        c = far + d * np.linalg.norm(half)
        return BoxRegionGoal(self.site, tuple(c - half), tuple(c + half), self.weight)

    def conflict(self, other):
        """A box beside it along x, a gap away."""
        gap = float(np.linalg.norm(other.anchor() - self.anchor()))
        shift = np.array([self.upper[0] - self.lower[0] + gap, 0.0, 0.0])
        return BoxRegionGoal(
            self.site,
            tuple(np.asarray(self.lower) + shift),
            tuple(np.asarray(self.upper) + shift),
            other.weight,
        )
