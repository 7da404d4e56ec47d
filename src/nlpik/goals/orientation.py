"""Orientation goal on the two axes of the 9D end effector.

The goal is an orthonormal pair {x_g, y_g}; with the site's axes x_e, y_e (first two columns of
its rotation matrix) the potential is P = c_x²|x_g − x_e|² + c_y²|y_g − y_e|²  (Zhao & Badler),
where the scale factors c_x, c_y [m] make orientation commensurate with position when the two are
combined.  For unit axes |x_g − x_e|² + |y_g − y_e|² = 4 − 2(x_g·x_e + y_g·y_e).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from nlpik.errors import GoalError
from nlpik.goals import verdict
from nlpik.goals.base import Goal, check_site, check_vec, check_weight
from nlpik.goals.marker import Marker, triad
from nlpik.goals.registry import register_goal
from nlpik.spatial.quaternion import quat_to_matrix


def axes_from(goal: str, quat=None, x_axis=None, y_axis=None, tol: float = 1e-6):
    """An orthonormal pair (x_g, y_g) from a quaternion (w, x, y, z) or from two axes."""
    if quat is not None:
        if x_axis is not None or y_axis is not None:
            raise GoalError(f"{goal}: give either a quaternion or x_axis/y_axis, not both")
        q = np.asarray(check_vec(goal, "quaternion (w, x, y, z)", quat, 4))
        n = np.linalg.norm(q)
        if abs(n - 1.0) > 1e-3:
            raise GoalError(f"{goal}: quaternion must be unit length (w, x, y, z); |q| = {n:.6g}")
        R = quat_to_matrix(q / n)
        return tuple(R[:, 0]), tuple(R[:, 1])
    if x_axis is None or y_axis is None:
        raise GoalError(f"{goal}: an orientation needs a quaternion or both x_axis and y_axis")
    x = np.asarray(check_vec(goal, "x_axis", x_axis, 3))
    y = np.asarray(check_vec(goal, "y_axis", y_axis, 3))
    if abs(np.linalg.norm(x) - 1) > tol or abs(np.linalg.norm(y) - 1) > tol or abs(x @ y) > tol:
        raise GoalError(
            f"{goal}: x_axis and y_axis must be orthonormal (unit length, x·y = 0); "
            f"got |x| = {np.linalg.norm(x):.6g}, |y| = {np.linalg.norm(y):.6g}, x·y = {x @ y:.3g}"
        )
    return tuple(map(float, x)), tuple(map(float, y))


def from_quat_table(cls, table: dict, leading: tuple[str, ...]):
    """A goal of ``cls`` from its table: its fields, or ``quat`` = (w, x, y, z) instead of
    x_axis/y_axis, given to ``cls.from_quat`` after the ``leading`` fields (orientation, pose)."""
    if "quat" not in table:
        return cls(**table)
    table = dict(table)
    quat = table.pop("quat")
    if "x_axis" in table or "y_axis" in table:
        raise GoalError(f"{cls.kind}: give either a quaternion or x_axis/y_axis, not both")
    return cls.from_quat(*(table.pop(k, None) for k in leading), quat, **table)


def set_orientation_fields(goal) -> None:
    """Validate and normalise a goal's ``x_axis``, ``y_axis``, ``weight`` and ``scale`` in place
    (shared by the orientation and pose goals; for frozen dataclasses' ``__post_init__``)."""
    x, y = axes_from(goal.name, x_axis=goal.x_axis, y_axis=goal.y_axis)
    object.__setattr__(goal, "x_axis", x)
    object.__setattr__(goal, "y_axis", y)
    object.__setattr__(goal, "weight", check_weight(goal.name, goal.weight))
    sc = check_vec(goal.name, "scale (c_x, c_y)", goal.scale, 2)
    if min(sc) < 0:
        raise GoalError(f"{goal.name}: scale factors must be >= 0; got {sc}")
    object.__setattr__(goal, "scale", sc)


def goal_matrix(x_g, y_g) -> np.ndarray:
    """R_g = [x_g, y_g, x_g × y_g] (3×3)."""
    x, y = np.asarray(x_g, dtype=float), np.asarray(y_g, dtype=float)
    z = (x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0])
    return np.column_stack([x, y, z])


def angle_to_axes(x_g, y_g, R: np.ndarray) -> float:
    """Angle [rad] of the rotation between frame R and the goal frame (x_g, y_g, x_g × y_g), from
    the goal axes as given (sequences of 3).

    atan2(sin, cos) of M = R_gᵀ R (sin from its skew part, cos from its trace): accurate down to
    round-off near 0 as well as near π, where arccos of the trace alone bottoms out near 1e-8 rad.
    """
    x0, x1, x2 = x_g
    y0, y1, y2 = y_g
    Rg_t = ((x0, x1, x2), (y0, y1, y2), (x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0))
    M = (np.array(Rg_t) @ R).tolist()  # Python floats: the rest is scalar arithmetic
    s = 0.5 * math.sqrt(
        (M[2][1] - M[1][2]) ** 2 + (M[0][2] - M[2][0]) ** 2 + (M[1][0] - M[0][1]) ** 2
    )
    return math.atan2(s, (M[0][0] + M[1][1] + M[2][2] - 1.0) / 2.0)


def angles_to_axes(x_g, y_g, R: np.ndarray) -> np.ndarray:
    """:func:`angle_to_axes` at n rotations at once: R ``(n, 3, 3)`` → ``(n,)`` [rad]."""
    return rotation_angles(goal_matrix(x_g, y_g).T @ R)  # R_gᵀ R (n, 3, 3)


def angles_to_axes_rows(x_g: np.ndarray, y_g: np.ndarray, R: np.ndarray) -> np.ndarray:
    """:func:`angles_to_axes` with goal axes of their own per rotation: x_g, y_g ``(n, 3)``, R
    ``(n, 3, 3)`` → ``(n,)`` [rad]."""
    Rg_t = np.stack([x_g, y_g, np.cross(x_g, y_g)], axis=1)  # (n, 3, 3): rows x_g, y_g, z_g
    return rotation_angles(Rg_t @ R)


def rotation_angles(M: np.ndarray) -> np.ndarray:
    """Rotation angles [rad] of n rotation matrices ``M`` ``(n, 3, 3)``: atan2 of the skew part's
    norm and the trace's cosine (as :func:`angle_to_axes`)."""
    s = 0.5 * np.sqrt(
        (M[:, 2, 1] - M[:, 1, 2]) ** 2
        + (M[:, 0, 2] - M[:, 2, 0]) ** 2
        + (M[:, 1, 0] - M[:, 0, 1]) ** 2
    )
    c = (M[:, 0, 0] + M[:, 1, 1] + M[:, 2, 2] - 1.0) / 2.0
    return np.arctan2(s, c)


#: Smallest tolerance band [unit-axis difference] of a hard orientation row.  The six rows
#: x_g − x_e, y_g − y_e express only three rotational conditions; as exact equalities an
#: interior-point method counts more equalities than freedoms (IPOPT stops with
#: Not_Enough_Degrees_Of_Freedom on a 7-DoF arm), so hard orientation rows are two-sided bands.
MIN_ORIENTATION_BAND = 1e-8


def orientation_residual(R, x_g, y_g, c_x, c_y):
    """[c_x (x_g − x_e); c_y (y_g − y_e)] (6)."""
    return ca.vertcat(c_x * (x_g - R[:, 0]), c_y * (y_g - R[:, 1]))


def orientation_verdict(r, w, x_g, y_g, c_x, c_y, tau):
    """The verdict (:mod:`~nlpik.goals.verdict`) on the orientation error from the six rows
    r = √w [c_x (x_g − x_e); c_y (y_g − y_e)], against the tolerance ``tau`` [rad].

    With a = x_g − x_e and b = y_g − y_e read off the rows, the third axes z = x × y differ by
    Δz = z_g − z_e = x_g × b + a × y_g − a × b, and for the rotation M = R_gᵀR_e by θ,
    |a|² + |b|² + |Δz|² = ‖R_g − R_e‖²_F = 2(3 − tr M) = 8 sin²(θ/2) = 2 chord(θ)²: the angle
    itself, about every axis (differences, not a cosine: accurate at small angles too).
    UNDECIDED where √w c_x or √w c_y is 0 (the rows say nothing then).
    """
    kx, ky = ca.sqrt(w) * c_x, ca.sqrt(w) * c_y
    a = r[0:3] / ca.fmax(kx, 1e-300)
    b = r[3:6] / ca.fmax(ky, 1e-300)
    dz = ca.cross(x_g, b) + ca.cross(a, y_g) - ca.cross(a, b)
    s = ca.sumsqr(a) + ca.sumsqr(b) + ca.sumsqr(dz)
    decided = ca.logic_and(kx > 0, ky > 0)
    return ca.if_else(decided, verdict.within(s, 2 * verdict.chord(tau) ** 2), verdict.UNDECIDED)


@register_goal
@dataclass(frozen=True)
class OrientationGoal(Goal):
    """Turn ``site`` so its x and y axes match (x_axis, y_axis); also built from a quaternion.

    ``scale`` = (c_x, c_y) [m]; use :meth:`from_quat` for a (w, x, y, z) target.
    """

    site: str
    x_axis: tuple[float, float, float]
    y_axis: tuple[float, float, float]
    weight: float = 1.0
    scale: tuple[float, float] = (1.0, 1.0)

    value_fields = (("x_axis", 3), ("y_axis", 3), ("scale", 2))

    kind = "orientation"
    inline = "orientation:SITE:qw,qx,qy,qz"
    table_extras = ("quat",)
    template_keys = {"scale": 2}

    def __post_init__(self) -> None:
        object.__setattr__(self, "site", check_site("orientation goal", self.site))
        set_orientation_fields(self)

    @classmethod
    def from_quat(cls, site: str, quat, weight: float = 1.0, scale=(1.0, 1.0)) -> OrientationGoal:
        """From a unit quaternion (w, x, y, z)."""
        x, y = axes_from(f"orientation:{site}", quat=quat)
        return cls(site, x, y, weight, scale)

    def residual(self, ctx, v):
        """The six rows [c_x (x_goal − x); c_y (y_goal − y)] of the goal's and the site's axes."""
        R, _ = ctx.frame(self.site)
        return orientation_residual(R, v[0:3], v[3:6], v[6], v[7])

    def constraint(self, ctx, v, tol):
        """The residual rows in ±max(tol, :data:`MIN_ORIENTATION_BAND`)."""
        r = self.residual(ctx, v)
        band = max(tol, MIN_ORIENTATION_BAND)
        return r, np.full(6, -band), np.full(6, band)

    def certificate(self, r, v, w, tol):
        """The angle from the rows (:func:`orientation_verdict`)."""
        return orientation_verdict(r, w, v[0:3], v[3:6], v[6], v[7], tol["orientation"])

    def relaxed_scales(self):
        """c_x (value 6) multiplies rows 0–2, c_y (value 7) rows 3–5."""
        return ((6, range(0, 3)), (7, range(3, 6)))

    def errors(self, R, p, q):
        """The orientation error: the rotation angle [rad] from the goal frame to the site's."""
        return {"orientation": angle_to_axes(self.x_axis, self.y_axis, R)}

    def errors_many(self, R, p, q):
        """:meth:`errors` at n frames."""
        return {"orientation": angles_to_axes(self.x_axis, self.y_axis, R)}

    def marker(self, view):
        """The goal's axes as a triad at the site (x longest, then y, then z)."""
        _, p = view.frame(self.site)
        return Marker((triad("triad", p, goal_matrix(self.x_axis, self.y_axis), view.size),), p)

    def errors_rows(self, values, R, p, q):
        """:meth:`errors` at n frames, each against its own packed targets (n, 8)."""
        return {"orientation": angles_to_axes_rows(values[:, 0:3], values[:, 3:6], R)}

    @classmethod
    def from_inline(cls, site, values, weight):
        """From the inline quaternion (w, x, y, z)."""
        return cls.from_quat(site, values[0], weight)

    @classmethod
    def from_table(cls, table):
        """Fields, or ``quat`` = (w, x, y, z) instead of x_axis/y_axis."""
        return from_quat_table(cls, table, ("site",))

    @classmethod
    def reachable(cls, figure, site, R, p, rng, weight=1.0, scale=(1.0, 1.0), **options):
        """The site's orientation in frame R."""
        return cls(site, tuple(R[:, 0]), tuple(R[:, 1]), weight, tuple(scale))
