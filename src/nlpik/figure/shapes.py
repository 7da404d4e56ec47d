"""Collision primitives fixed to a figure's links: capsules (and spheres, capsules of no length).

A :class:`Capsule` is the set of points within ``radius`` of the segment from ``a`` to ``b``, both
given in the frame of the joint it is fixed to (its link).  A sphere is a capsule with a = b.
What the importers make of the geometry their files give:

* sphere → a sphere; capsule → the capsule; cylinder (radius r, length L) → the capsule of radius
  r on the cylinder's axis from −L/2 to L/2, which holds the cylinder;
* box (half-extents a ≥ b ≥ c) → its bounding capsule: on the longest axis from −a to a, radius
  √(b² + c²), which holds every corner;
* meshes, planes on links, ellipsoids beyond a sphere → not turned into capsules (the importers'
  summary warning counts them).

Self-collision pairs and the distances between capsules are in :mod:`nlpik.collision`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nlpik.errors import FigureError, choices, did_you_mean


def _point(value, what: str) -> tuple[float, float, float]:
    try:
        a = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise FigureError(f"{what} must be 3 numbers [m]; got {value!r}") from None
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise FigureError(f"{what} must be 3 finite numbers [m]; got {value!r}")
    return tuple(float(x) for x in a)


@dataclass(frozen=True)
class Capsule:
    """Points within ``radius`` [m] of the segment a–b, fixed in the frame of joint ``parent``.

    Args:
        name: unique among the figure's shapes.
        parent: the joint (link) it moves with, or ``None`` for the world.
        a, b: the segment's ends [m] in the parent frame; a = b is a sphere.
        radius: [m], finite and >= 0 (a negative radius is refused).
    """

    name: str
    parent: str | None
    a: tuple[float, float, float]
    b: tuple[float, float, float]
    radius: float

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise FigureError(f"a capsule needs a non-empty name; got {self.name!r}")
        where = f"capsule {self.name!r}"
        try:
            r = float(self.radius)
        except (TypeError, ValueError):
            raise FigureError(
                f"{where}: radius must be a number [m]; got {self.radius!r}"
            ) from None
        if not math.isfinite(r) or r < 0:
            raise FigureError(f"{where}: radius must be finite and >= 0 [m]; got {self.radius!r}")
        object.__setattr__(self, "radius", r)
        object.__setattr__(self, "a", _point(self.a, f"{where}: a"))
        object.__setattr__(self, "b", _point(self.b, f"{where}: b"))

    @property
    def is_sphere(self) -> bool:
        """Whether the segment has no length."""
        return self.a == self.b

    @property
    def length(self) -> float:
        """The segment's length |b − a| [m] (the capsule is that plus 2 radius long)."""
        return float(np.linalg.norm(np.subtract(self.b, self.a)))


def sphere(name: str, parent: str | None, center, radius: float) -> Capsule:
    """A sphere: a capsule of no length."""
    return Capsule(name, parent, center, center, radius)


def capsule_on_axis(name: str, parent, center, R, axis: int, half: float, radius: float):
    """The capsule from center − half·R[:, axis] to center + half·R[:, axis] (R a 3×3 rotation)."""
    c = np.asarray(center, dtype=float)
    d = np.asarray(R, dtype=float)[:, axis] * half
    return Capsule(name, parent, c - d, c + d, radius)


def box_capsule(name: str, parent, center, R, half_extents) -> Capsule:
    """The bounding capsule of a box: on its longest axis, radius the hypot of the other two."""
    h = np.asarray(half_extents, dtype=float)
    if h.shape != (3,) or not np.all(np.isfinite(h)) or np.any(h < 0):
        raise FigureError(f"box {name!r}: half-extents must be 3 numbers >= 0; got {half_extents}")
    k = int(np.argmax(h))
    rest = np.delete(h, k)
    return capsule_on_axis(name, parent, center, R, k, h[k], float(np.hypot(*rest)))


def check_shapes(figure: str, shapes: tuple[Capsule, ...], joints: set[str]) -> None:
    """Raise :class:`FigureError` for a duplicate name or an unknown parent joint."""
    seen: set[str] = set()
    for s in shapes:
        if not isinstance(s, Capsule):
            raise FigureError(f"figure {figure!r}: shapes must be Capsule; got {type(s).__name__}")
        if s.name in seen:
            raise FigureError(f"figure {figure!r}: duplicate shape name {s.name!r}")
        seen.add(s.name)
        if s.parent is not None and s.parent not in joints:
            raise FigureError(
                f"figure {figure!r}: capsule {s.name!r} has unknown parent joint "
                f"{s.parent!r}{did_you_mean(s.parent, joints)}; valid: None (the world) or "
                f"{choices(sorted(joints))}"
            )
