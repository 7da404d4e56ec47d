"""Support goal (balance): the centre of mass's ground projection inside the support polygon.

The support polygon is the convex hull of the contact sites' ground projections (both feet's
corner sites, say, or the feet and a hand), and it moves with them.  With s(θ) the signed
distance of the centre of mass's projection from it (:mod:`nlpik.collision.support`: < 0 inside)
and a margin m, the goal asks s + m ≤ 0 — at least m inside (a negative margin allows |m|
outside; one site asks the CM within |m| of it).  Soft, r = max(0, s + m), a C¹ potential; hard,
the one row s + m ≤ tol.  Its measure ``support`` [m] is max(0, s + m).  World z is up.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from nlpik.collision.support import support_distance
from nlpik.errors import GoalError
from nlpik.goals import verdict
from nlpik.goals.base import Goal, check_weight, inline_numbers
from nlpik.goals.com import check_mass_declared
from nlpik.goals.frame_values import frames_at
from nlpik.goals.marker import Marker, polygon, sphere
from nlpik.goals.registry import register_goal
from nlpik.kinematics.fk import kinematics


@register_goal
@dataclass(frozen=True)
class SupportGoal(Goal):
    """Keep the centre of mass's ground projection at least ``margin`` [m] inside the convex hull
    of the ``sites``' ground projections."""

    sites: tuple[str, ...]
    margin: float = 0.0
    weight: float = 1.0

    template_keys = {"sites": "names", "margin": "number"}
    kind = "support"
    inline = "support:SITE,SITE,...[:margin]"

    def value_layout(self):
        """The margin [m] (an NLP parameter)."""
        return (("margin", 1),)

    def values(self) -> np.ndarray:
        """The margin, packed."""
        return np.array([self.margin], dtype=float)

    def __post_init__(self) -> None:
        sites = (self.sites,) if isinstance(self.sites, str) else tuple(self.sites)
        if len(sites) < 1 or not all(isinstance(s, str) and s for s in sites):
            raise GoalError(
                f"support goal: a support polygon needs at least one contact site; got {sites!r}"
            )
        if len(set(sites)) != len(sites):
            raise GoalError(f"support goal: a contact site is named twice in {list(sites)}")
        m = np.asarray(self.margin, dtype=float).reshape(-1)
        if m.size != 1 or not np.isfinite(m[0]):
            raise GoalError(
                f"support goal: margin must be a finite number [m]; got {self.margin!r}"
            )
        object.__setattr__(self, "sites", sites)
        object.__setattr__(self, "margin", float(m[0]))
        object.__setattr__(self, "weight", check_weight(self.name, self.weight))

    def _unpacked(self, values):
        return {"margin": float(np.asarray(values, dtype=float).reshape(-1)[0])}

    @property
    def site(self) -> None:
        """A support goal reads several sites, not one."""
        return None

    def structure(self) -> tuple:
        """Kind and contact sites."""
        return (self.kind, self.sites)

    @classmethod
    def parse_inline(cls, parts, weight, spec):
        """``support:a,b,c`` or ``support:a,b,c:margin``."""
        if len(parts) not in (1, 2) or not parts[0]:
            raise GoalError(f"goal {spec!r}: expected the form {cls.inline}")
        margin = inline_numbers(parts[1], 1, "margin", spec)[0] if len(parts) == 2 else 0.0
        return cls(tuple(s for s in parts[0].split(",") if s), margin, weight)

    def _distance(self, ctx):
        return support_distance(ctx.com(), [ctx.frame(s)[1] for s in self.sites])

    def residual(self, ctx, v):
        """The residual r = max(0, s + m) [m]: zero while the CM is m inside the polygon."""
        return ca.fmax(0, self._distance(ctx) + v[0])

    def constraint(self, ctx, v, tol):
        """The one row s + m ≤ tol."""
        return self._distance(ctx) + v[0], np.array([-np.inf]), np.array([tol])

    def certificate(self, r, v, w, tol):
        """The measure is the residual itself."""
        return verdict.distance(r, w, tol["support"])

    def check(self, figure):
        """Every contact site must exist, and the figure's centre of mass be known."""
        for s in self.sites:
            if s not in figure.site_index:
                raise GoalError(f"{self.name}: {figure.no_site(s)}")
        check_mass_declared(figure, self.name)

    def errors(self, R, p, q):
        """Needs the figure: the judge calls :meth:`errors_in`."""
        raise GoalError(f"{self.name}: its error needs the figure's frames (errors_in)")

    def errors_in(self, frames):
        """``support`` [m]: how far the projection is outside the polygon shrunk by the margin."""
        points = [frames.site(s)[1] for s in self.sites]
        s = support_distance(frames.com(), points)
        out = np.maximum(0.0, s + self.margin)
        return {"support": out if frames.batched else float(out)}

    @classmethod
    def reachable(
        cls, figure, site, R, p, rng, weight=1.0, q=None, sites=None, margin=None, **options
    ):
        """The margin the random pose ``q`` meets exactly (at most the template's ``margin``), on
        ``sites`` (default: the site)."""
        if q is None:
            raise GoalError("support goals need the random pose to draw a reachable target")
        sites = tuple(sites) if sites else (site,)
        frames = frames_at(figure, q)
        d = support_distance(frames.com(), [frames.site(x)[1] for x in sites])
        return cls(sites, -float(d) if margin is None else min(float(margin), -float(d)), weight)

    def marker(self, view):
        """The support polygon on the ground and the centre of mass's projection on it."""
        pts = np.array([view.frame(s)[1] for s in self.sites])
        hull = _hull(pts)
        ground = float(pts[:, 2].min())
        c = kinematics(view.figure).com(view.q)
        foot = np.array([c[0], c[1], ground])
        shapes = [sphere("com", foot, view.radius)]
        if len(hull) >= 3:
            shapes.insert(0, polygon("polygon", np.c_[hull, np.full(len(hull), ground)]))
        return Marker(tuple(shapes), foot)


def _hull(points: np.ndarray) -> np.ndarray:
    """The x-y convex hull of ``points`` (n, 3), counter-clockwise (Andrew's monotone chain)."""
    xy = sorted({(float(x), float(y)) for x, y in points[:, :2]})
    if len(xy) <= 2:
        return np.array(xy)

    def half(seq):
        out: list = []
        for p in seq:
            while len(out) >= 2 and _turn(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out[:-1]

    return np.array(half(xy) + half(xy[::-1]))


def _turn(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
