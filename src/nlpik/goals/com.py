"""Centre-of-mass goal: the figure's centre of mass c(θ) at a point, or its ground projection.

r = t − c (3 rows), or with ``horizontal`` the first two, (t − c)ₓᵧ: the projection on the
ground (world z is up).  P = |r|² is least squares, so the soft goal runs on every back end that
takes soft goals, the fast path included; as a hard goal it is |r| ≤ tol (one norm row).  Its
error measure ``com`` [m] is |r|.  c is the one FK's expression (:mod:`nlpik.kinematics.com`),
so a figure needs a mass model with every moving link's mass declared — a URDF link without an
``<inertial>`` on a moving joint is refused by name.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from nlpik.errors import FigureError, GoalError
from nlpik.figure.mass import undeclared
from nlpik.goals import verdict
from nlpik.goals.base import Goal, check_vec, check_weight, inline_numbers, norm_within
from nlpik.goals.marker import Marker, segments, sphere
from nlpik.goals.registry import register_goal
from nlpik.kinematics.com import check_mass_model
from nlpik.kinematics.fk import kinematics


def check_mass_declared(figure, goal: str) -> None:
    """Refuse a figure whose centre of mass is unknown: no masses, or moving links without one."""
    try:
        check_mass_model(figure)
    except FigureError as exc:
        raise GoalError(f"{goal}: {exc}") from None
    missing = undeclared(figure.masses)
    if missing:
        raise GoalError(
            f"{goal}: figure {figure.name!r} has moving links without a declared mass, so its "
            f"centre of mass is unknown: {', '.join(missing)}; give them <inertial> elements, "
            "or load the URDF with massless=True to take them as massless"
        )


@register_goal
@dataclass(frozen=True)
class CenterOfMassGoal(Goal):
    """Put the centre of mass at ``target`` [m]; ``horizontal``: only its ground projection
    (x, y; the target's z is ignored)."""

    target: tuple[float, float, float]
    horizontal: bool = False
    weight: float = 1.0

    value_fields = (("target", 3),)

    template_keys = {"horizontal": "bool"}
    kind = "com"
    inline = "com:x,y,z (or com:x,y, the ground projection)"

    def __post_init__(self) -> None:
        t = self.target
        if self.horizontal and np.size(t) == 2:
            t = (*np.asarray(t, dtype=float), 0.0)
        object.__setattr__(self, "target", check_vec(self.name, "target", t, 3))
        object.__setattr__(self, "horizontal", bool(self.horizontal))
        object.__setattr__(self, "weight", check_weight(self.name, self.weight))

    @property
    def site(self) -> None:
        """A centre-of-mass goal reads no site."""
        return None

    def structure(self) -> tuple:
        """Kind, projection and size."""
        return (self.kind, self.horizontal, self.n_values)

    @classmethod
    def parse_inline(cls, parts, weight, spec):
        """``com:x,y,z`` or ``com:x,y`` (the ground projection)."""
        if len(parts) != 1:
            raise GoalError(f"goal {spec!r}: expected com:x,y,z or com:x,y")
        nums = inline_numbers(parts[0], None, "target", spec)
        if len(nums) not in (2, 3):
            raise GoalError(f"goal {spec!r}: the target needs 3 numbers (or 2, x and y)")
        return cls(tuple(nums), horizontal=len(nums) == 2, weight=weight)

    def _rows(self) -> slice:
        return slice(0, 2) if self.horizontal else slice(0, 3)

    def residual(self, ctx, v):
        """The residual r = t − c [m] (its x and y with ``horizontal``)."""
        return (v[0:3] - ctx.com())[self._rows()]

    def constraint(self, ctx, v, tol):
        """|t − c| ≤ tol: one norm row."""
        return norm_within(self.residual(ctx, v), tol)

    def certificate(self, r, v, w, tol):
        """The error is the norm of the residual."""
        return verdict.distance(r, w, tol["com"])

    def check(self, figure):
        """The figure must have a mass model with every moving link's mass declared."""
        check_mass_declared(figure, self.name)

    def errors(self, R, p, q):
        """Needs the figure: the judge calls :meth:`errors_in`."""
        raise GoalError(f"{self.name}: its error needs the figure's centre of mass (errors_in)")

    def errors_in(self, frames):
        """``com`` [m]: |t − c| (ground projection with ``horizontal``)."""
        d = (np.asarray(self.target) - frames.com())[..., self._rows()]
        return {"com": np.linalg.norm(d, axis=-1) if frames.batched else float(np.linalg.norm(d))}

    def marker(self, view):
        """A sphere at the target (on the ground for a projection) and the error segment."""
        c = kinematics(view.figure).com(view.q)
        t = np.array(self.target, dtype=float)
        if self.horizontal:
            t[2] = c[2]
        return Marker((sphere("target", t, view.radius), segments("error", c, t)), t)

    def handle(self):
        """The target."""
        return np.asarray(self.target, dtype=float)

    def moved(self, shift):
        """The target moved by ``shift``."""
        return replace(self, target=tuple(np.add(self.target, shift)))

    @classmethod
    def reachable(cls, figure, site, R, p, rng, weight=1.0, q=None, horizontal=False, **options):
        """The centre of mass of the random pose ``q``."""
        if q is None:
            raise GoalError("com goals need the random pose to draw a reachable target")
        return cls(tuple(kinematics(figure).com(q)), bool(horizontal), weight)
