"""9D pose goal on e(θ) = (p, x̂, ŷ): position and orientation together.

P = |p_g − p|² + c_x²|x_g − x_e|² + c_y²|y_g − y_e|², the position goal and the orientation goal
combined, with the scale factors c_x, c_y [m] making one radian-ish of turn worth c metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from nlpik.goals import verdict
from nlpik.goals.base import Goal, check_site, check_vec, norm_within
from nlpik.goals.marker import Marker, segments, sphere, triad
from nlpik.goals.orientation import (
    MIN_ORIENTATION_BAND,
    angle_to_axes,
    angles_to_axes,
    angles_to_axes_rows,
    axes_from,
    from_quat_table,
    goal_matrix,
    orientation_residual,
    orientation_verdict,
    set_orientation_fields,
)
from nlpik.goals.registry import register_goal


@register_goal
@dataclass(frozen=True)
class PoseGoal(Goal):
    """Put ``site`` at ``target`` [m] with axes (x_axis, y_axis); :meth:`from_quat` takes
    (w, x, y, z)."""

    site: str
    target: tuple[float, float, float]
    x_axis: tuple[float, float, float]
    y_axis: tuple[float, float, float]
    weight: float = 1.0
    scale: tuple[float, float] = (0.5, 0.5)

    value_fields = (("target", 3), ("x_axis", 3), ("y_axis", 3), ("scale", 2))

    kind = "pose"
    inline = "pose:SITE:x,y,z:qw,qx,qy,qz"
    table_extras = ("quat",)
    template_keys = {"scale": 2}

    def __post_init__(self) -> None:
        object.__setattr__(self, "site", check_site("pose goal", self.site))
        object.__setattr__(self, "target", check_vec(self.name, "target", self.target, 3))
        set_orientation_fields(self)

    @classmethod
    def from_quat(cls, site: str, target, quat, weight: float = 1.0, scale=(0.5, 0.5)) -> PoseGoal:
        """From a position [m] and a unit quaternion (w, x, y, z)."""
        x, y = axes_from(f"pose:{site}", quat=quat)
        return cls(site, target, x, y, weight, scale)

    @classmethod
    def from_matrix(cls, site: str, T, weight: float = 1.0, scale=(0.5, 0.5)) -> PoseGoal:
        """From a homogeneous 4×4 T_world_goal."""
        T = np.asarray(T, dtype=float)
        return cls(site, tuple(T[:3, 3]), tuple(T[:3, 0]), tuple(T[:3, 1]), weight, scale)

    def residual(self, ctx, v):
        """The position rows p_goal − p [m] followed by the six orientation rows."""
        R, p = ctx.frame(self.site)
        return ca.vertcat(v[0:3] - p, orientation_residual(R, v[3:6], v[6:9], v[9], v[10]))

    def constraint(self, ctx, v, tol):
        """|p_goal − p| ≤ tol and the orientation rows in ±max(tol, MIN_ORIENTATION_BAND).

        The position is one norm row (:func:`~nlpik.goals.base.norm_within`); the six orientation
        rows are redundant, so they are bands.
        """
        R, p = ctx.frame(self.site)
        gp, lo, hi = norm_within(v[0:3] - p, tol)
        band = max(tol, MIN_ORIENTATION_BAND)
        rows = ca.vertcat(gp, orientation_residual(R, v[3:6], v[6:9], v[9], v[10]))
        return rows, np.concatenate([lo, np.full(6, -band)]), np.concatenate([hi, np.full(6, band)])

    def certificate(self, r, v, w, tol):
        """The position error from rows 0–2, the angle from rows 3–8."""
        return verdict.combine(
            [
                verdict.distance(r[0:3], w, tol["position"]),
                orientation_verdict(r[3:9], w, v[3:6], v[6:9], v[9], v[10], tol["orientation"]),
            ]
        )

    def relaxed_scales(self):
        """c_x (value 9) multiplies rows 3–5, c_y (value 10) rows 6–8."""
        return ((9, range(3, 6)), (10, range(6, 9)))

    def errors(self, R, p, q):
        """The position error [m] and the orientation error [rad]."""
        return {
            "position": math.dist(self.target, p),
            "orientation": angle_to_axes(self.x_axis, self.y_axis, R),
        }

    def errors_many(self, R, p, q):
        """:meth:`errors` at n frames."""
        return {
            "position": np.linalg.norm(p - np.asarray(self.target), axis=1),
            "orientation": angles_to_axes(self.x_axis, self.y_axis, R),
        }

    def marker(self, view):
        """The target sphere, the goal's triad at the target and the error segment to it."""
        _, p = view.frame(self.site)
        t = np.asarray(self.target)
        Rg = goal_matrix(self.x_axis, self.y_axis)
        return Marker(
            (
                sphere("target", t, view.radius),
                triad("triad", t, Rg, view.size),
                segments("error", p, t),
            ),
            t,
        )

    def handle(self):
        """The target position."""
        return np.asarray(self.target, dtype=float)

    def moved(self, shift):
        """The target moved by ``shift`` (its orientation kept)."""
        return replace(self, target=tuple(np.add(self.target, shift)))

    def errors_rows(self, values, R, p, q):
        """:meth:`errors` at n frames, each against its own packed targets (n, 11)."""
        return {
            "position": np.linalg.norm(p - values[:, 0:3], axis=1),
            "orientation": angles_to_axes_rows(values[:, 3:6], values[:, 6:9], R),
        }

    @classmethod
    def from_inline(cls, site, values, weight):
        """From the inline position [m] and quaternion (w, x, y, z)."""
        return cls.from_quat(site, values[0], values[1], weight)

    @classmethod
    def from_table(cls, table):
        """Fields, or ``quat`` = (w, x, y, z) instead of x_axis/y_axis."""
        return from_quat_table(cls, table, ("site", "target"))

    @classmethod
    def reachable(cls, figure, site, R, p, rng, weight=1.0, scale=(0.5, 0.5), **options):
        """The site's frame (R, p) itself."""
        return cls(site, tuple(p), tuple(R[:, 0]), tuple(R[:, 1]), weight, tuple(scale))

    def beyond(self, base, far, d, rng):
        """The same orientation with the target moved to ``far``."""
        return PoseGoal(self.site, tuple(far), self.x_axis, self.y_axis, self.weight, self.scale)
