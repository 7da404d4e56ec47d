"""Aim goal: an end-effector axis points at a point (eyes at a target, a tool at a spot).

With a the site's chosen axis in world coordinates and d = (t − p)/|t − p| the unit direction
from the site to the target, r = a − d, so P = |a − d|² = 2 − 2 cos(angle between them).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from nlpik.goals import verdict
from nlpik.goals.base import Goal, check_site, check_unit, check_vec, check_weight, safe_norm
from nlpik.goals.marker import Marker, segments, sphere
from nlpik.goals.registry import register_goal


@register_goal
@dataclass(frozen=True)
class AimGoal(Goal):
    """Point ``site``'s local ``axis`` (default x, the gaze of the ``eyes`` site) at ``target``
    [m]."""

    site: str
    target: tuple[float, float, float]
    weight: float = 1.0
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)

    value_fields = (("target", 3),)

    kind = "aim"
    inline = "aim:SITE:x,y,z"
    template_keys = {"axis": 3}

    def __post_init__(self) -> None:
        object.__setattr__(self, "site", check_site("aim goal", self.site))
        object.__setattr__(self, "target", check_vec(self.name, "target", self.target, 3))
        object.__setattr__(self, "weight", check_weight(self.name, self.weight))
        object.__setattr__(self, "axis", check_unit(self.name, "axis", self.axis))

    def structure(self):
        """The base structure plus the aim axis (a constant of the built problem)."""
        return super().structure() + (self.axis,)

    def residual(self, ctx, v):
        """The residual r = a − d: the world aim axis minus the unit direction to the target."""
        R, p = ctx.frame(self.site)
        a = ca.mtimes(R, ca.DM(self.axis))
        d = v[0:3] - p
        return a - d / safe_norm(d)

    def certificate(self, r, v, w, tol):
        """For unit vectors |a − d̂| = 2 sin(θ/2), the chord of the aim error θ."""
        return verdict.within(ca.sumsqr(r), w * verdict.chord(tol["aim"]) ** 2)

    def errors(self, R, p, q):
        """The aim error: the angle [rad] between the aim axis and the direction to the target."""
        a = R @ np.asarray(self.axis)
        d = np.asarray(self.target) - p
        if np.linalg.norm(d) < 1e-12:
            return {"aim": 0.0}
        # atan2(|a × d|, a·d): accurate near 0 and π, unlike arccos of the cosine
        return {"aim": float(np.arctan2(np.linalg.norm(np.cross(a, d)), a @ d))}

    def errors_many(self, R, p, q):
        """:meth:`errors` at n frames (0 where the site is on the target)."""
        a = R @ np.asarray(self.axis)  # (n, 3)
        d = np.asarray(self.target) - p
        angle = np.arctan2(np.linalg.norm(np.cross(a, d), axis=1), np.einsum("ij,ij->i", a, d))
        return {"aim": np.where(np.linalg.norm(d, axis=1) < 1e-12, 0.0, angle)}

    def marker(self, view):
        """The target sphere, the ray from the site to it, and the site's current aim axis
        (grey, as long as the ray)."""
        R, p = view.frame(self.site)
        t = np.asarray(self.target)
        gaze = p + np.linalg.norm(t - p) * (R @ np.asarray(self.axis))
        return Marker(
            (
                sphere("target", t, view.radius),
                segments("ray", p, t),
                segments("gaze", p, gaze, width=2.0, status=False),
            ),
            t,
        )

    def handle(self):
        """The target."""
        return np.asarray(self.target, dtype=float)

    def moved(self, shift):
        """The target moved by ``shift``."""
        return replace(self, target=tuple(np.add(self.target, shift)))

    @classmethod
    def reachable(cls, figure, site, R, p, rng, weight=1.0, axis=(1.0, 0.0, 0.0), **options):
        """The target 0.5–1.5 m along the site's aim axis."""
        axis = np.asarray(axis, dtype=float)
        dist = rng.uniform(0.5, 1.5)
        return cls(site, tuple(p + dist * (R @ axis) / np.linalg.norm(axis)), weight, tuple(axis))

    def conflict(self, other):
        """A perpendicular axis aimed at the same target: R·axis ⟂ R·axis' cannot both point at
        it."""
        axis = np.asarray(self.axis)
        perp = np.cross(axis, np.eye(3)[int(np.argmin(np.abs(axis)))])
        return AimGoal(self.site, self.target, other.weight, tuple(perp / np.linalg.norm(perp)))
