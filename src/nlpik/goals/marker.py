"""What a goal looks like in a picture: the marker a goal kind describes, drawn by any renderer.

Each goal kind says what to draw for it in its own module (:meth:`nlpik.goals.base.Goal.marker`)
as a :class:`Marker`: a few flat shapes in world coordinates — spheres, line segments, filled or
wireframe surfaces — and the point its label is written beside.  The renderer
(:mod:`nlpik.viz.goals`) turns the shapes into meshes, colours the ones marked ``status`` green
when the goal is met and magenta when it is missed (the others grey), and writes the goal's
:meth:`~nlpik.goals.base.Goal.marker_label`.  Nothing here imports a renderer: shapes are numpy
arrays, so the core works without pyvista.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from nlpik.measures import GOAL_MEASURES

if TYPE_CHECKING:
    from nlpik.figure.figure import Figure

#: A marker sphere's radius as a share of the scene's size.
MARKER_RADIUS = 0.022


@dataclass(frozen=True)
class MarkerView:
    """What a goal's marker may use: the drawn pose and the scale of the scene.

    Attributes:
        figure: the figure being drawn.
        q: its joint vector ``(dof,)``.
        site_R: rotations of every site ``(n_sites, 3, 3)`` at ``q`` (order of
            ``figure.sites``).
        site_p: positions of every site ``(n_sites, 3)`` [m].
        size: the scene's size [m]; markers scale with it.
    """

    figure: Figure
    q: np.ndarray
    site_R: np.ndarray
    site_p: np.ndarray
    size: float

    @property
    def radius(self) -> float:
        """The radius of a target sphere [m]."""
        return MARKER_RADIUS * self.size

    def frame(self, site: str | None) -> tuple[np.ndarray | None, np.ndarray | None]:
        """(R (3, 3), p (3,)) of ``site`` at the drawn pose; (None, None) for no site."""
        if site is None:
            return None, None
        j = self.figure.site_index[site]
        return self.site_R[j], self.site_p[j]


@dataclass(frozen=True)
class Shape:
    """One part of a marker, in world coordinates [m].

    Attributes:
        tag: its name, unique within the marker and the same at every pose.
        kind: ``"sphere"`` (``points`` is the centre (3,), ``radius`` its radius),
            ``"lines"`` (``points`` (2n, 3): n segments, point 2i to 2i + 1) or
            ``"surface"`` (``points`` (k, 3) and ``faces`` in VTK's flat form
            ``[n0, i, j, ..., n1, ...]``).
        points: see ``kind``.
        radius: a sphere's radius [m].
        faces: a surface's faces.
        status: coloured by met / missed (else drawn neutral grey: context, not the goal).
        width: line width [px] (lines, wireframe surfaces).
        opacity: 1 opaque, 0 invisible.
        wireframe: draw a surface's edges only.
    """

    tag: str
    kind: str
    points: np.ndarray
    radius: float = 0.0
    faces: np.ndarray | None = None
    status: bool = True
    width: float = 3.0
    opacity: float = 1.0
    wireframe: bool = False


@dataclass(frozen=True)
class Marker:
    """What to draw for a goal: its shapes and where its label goes (None: no label)."""

    shapes: tuple[Shape, ...] = ()
    anchor: np.ndarray | None = field(default=None)


def sphere(tag: str, centre, radius: float) -> Shape:
    """A sphere at ``centre`` [m] of ``radius`` [m], coloured by the goal's state."""
    return Shape(tag, "sphere", np.asarray(centre, dtype=float).reshape(3), radius=float(radius))


def segments(tag: str, *ends, width: float = 3.0, status: bool = True) -> Shape:
    """Line segments between consecutive pairs of ``ends`` (each a 3-vector [m])."""
    pts = np.asarray(ends, dtype=float).reshape(-1, 3)
    return Shape(tag, "lines", pts, status=status, width=width)


def polygon(tag: str, corners, opacity: float = 0.35) -> Shape:
    """A filled polygon through ``corners`` ``(k, 3)`` in order."""
    pts = np.asarray(corners, dtype=float).reshape(-1, 3)
    faces = np.concatenate([[len(pts)], np.arange(len(pts))])
    return Shape(tag, "surface", pts, faces=faces, opacity=opacity)


def triad(tag: str, origin, R, size: float) -> Shape:
    """A frame's axes as three segments from ``origin``: x longest, then y, then z
    (0.16, 0.12, 0.08 of the scene's ``size``)."""
    o = np.asarray(origin, dtype=float).reshape(3)
    tips = o + (np.asarray(R, dtype=float) * (np.array([0.16, 0.12, 0.08]) * size)).T
    return segments(tag, *[x for tip in tips for x in (o, tip)], width=4.0)


# Box corners are numbered by bits (x, y, z) = (b & 1, b >> 1 & 1, b >> 2 & 1).
BOX_FACES = np.array(
    [4, 0, 1, 3, 2, 4, 4, 5, 7, 6, 4, 0, 1, 5, 4, 4, 2, 3, 7, 6, 4, 0, 2, 6, 4, 4, 1, 3, 7, 5]
)


def box_corners(lower, upper) -> np.ndarray:
    """The 8 corners ``(8, 3)`` of the axis-aligned box [lower, upper], numbered as
    :data:`BOX_FACES` expects."""
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    bits = (np.arange(8)[:, None] >> np.arange(3)) & 1
    return np.where(bits == 1, hi, lo)


def perpendicular(n) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors perpendicular to the unit vector ``n`` and to each other."""
    n = np.asarray(n, dtype=float)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


#: Short names of the measures in labels.
_SHORT = {"position": "pos", "orientation": "rot", "distance": "dist"}


def format_errors(errors: dict[str, float]) -> str:
    """``"pos 2.3 mm, rot 1.2°"``: a goal's errors in readable units (lengths in mm or m,
    angles in degrees, other measures in their own unit)."""
    units = {m.name: m.unit for m in GOAL_MEASURES}
    parts = []
    for key, v in errors.items():
        unit, name = units.get(key, ""), _SHORT.get(key, key)
        if unit == "m":
            mm = v * 1e3
            text = f"{v:.3g} m" if mm >= 1e3 else f"{mm:.3g} mm" if mm >= 1e-3 else "< 0.001 mm"
        elif unit == "rad":
            deg = math.degrees(v)
            text = f"{deg:.3g}°" if deg >= 1e-3 else "< 0.001°"
        else:
            text = f"{v:.3g} {unit}".rstrip()
        parts.append(f"{name} {text}")
    return ", ".join(parts)
