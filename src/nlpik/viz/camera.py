"""The figure's up axis and a default camera that frames a set of points.

Built-in figures and URDF robots are z-up (x forward, y left); BVH files are y-up (z forward,
x left, the usual motion-capture convention).  A figure may say so itself with
``figure.meta["up"] = "x" | "y" | "z"``.  The default view looks at the figure from its front,
a little from its right and from above, far enough back that every given point is inside the
frame with a margin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nlpik.figure.figure import Figure
from nlpik.viz.backend import VizError

#: (forward, left, up) unit vectors in world coordinates for each up axis (right-handed:
#: forward × left = up).
BASES = {
    "z": ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
    "y": ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "x": ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)),
}


def up_axis(figure: Figure) -> str:
    """``"x"``, ``"y"`` or ``"z"``: ``meta["up"]`` if given, ``"y"`` for BVH, else ``"z"``."""
    up = figure.meta.get("up")
    if up is not None:
        if up not in BASES:
            raise VizError(f"figure {figure.name!r}: meta['up'] must be one of x, y, z; got {up!r}")
        return str(up)
    return "y" if figure.meta.get("format") == "bvh" else "z"


def basis(up: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(forward, left, up) unit vectors for the up axis ``up``."""
    if up not in BASES:
        raise VizError(f"up axis must be one of x, y, z; got {up!r}")
    return tuple(np.array(v) for v in BASES[up])  # type: ignore[return-value]


@dataclass(frozen=True)
class CameraPose:
    """A perspective camera.

    ``position``, ``focal_point`` [m], ``view_up`` (unit) and the vertical ``view_angle`` [deg].
    """

    position: tuple[float, float, float]
    focal_point: tuple[float, float, float]
    view_up: tuple[float, float, float]
    view_angle: float = 30.0

    def apply(self, camera) -> None:
        """Set a ``pyvista.Camera`` (or ``vtkCamera``) to this pose; clipping range reset."""
        camera.SetPosition(*self.position)
        camera.SetFocalPoint(*self.focal_point)
        camera.SetViewUp(*self.view_up)
        camera.SetViewAngle(self.view_angle)


def frame_points(
    points: np.ndarray,
    up: str,
    aspect: float,
    azimuth: float = -35.0,
    elevation: float = 15.0,
    view_angle: float = 30.0,
    margin: float = 1.15,
) -> CameraPose:
    """A camera that sees every point of ``points`` (shape (n, 3) [m]).

    Args:
        points: what must be inside the frame (link origins, sites, goal markers).
        up: the up axis (see :func:`up_axis`).
        aspect: image width / height.
        azimuth: [deg] about the up axis from the figure's front (negative: from its right).
        elevation: [deg] above the horizontal.
        view_angle: vertical field of view [deg].
        margin: factor on the distance that just fits the bounding sphere.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if not len(pts):
        raise VizError("nothing to frame: no finite points")
    fwd, left, upv = basis(up)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = (lo + hi) / 2
    radius = max(float(np.linalg.norm(pts - centre, axis=1).max()), 0.05)
    az, el = math.radians(azimuth), math.radians(elevation)
    direction = math.cos(el) * (math.cos(az) * fwd + math.sin(az) * left) + math.sin(el) * upv
    half_v = math.radians(view_angle) / 2
    half_h = math.atan(math.tan(half_v) * aspect)
    distance = margin * radius / math.sin(min(half_v, half_h))
    position = centre + distance * direction
    return CameraPose(tuple(position), tuple(centre), tuple(upv), view_angle)


def ground_level(points: np.ndarray, up: str) -> float:
    """Height [m] of a ground plane just below the lowest point along the up axis."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    k = "xyz".index(up)
    heights = pts[:, k][np.isfinite(pts[:, k])]
    extent = (
        float(np.ptp(pts[np.all(np.isfinite(pts), axis=1)], axis=0).max()) if len(heights) else 1.0
    )
    return float(heights.min()) - 0.01 * max(extent, 0.1) if len(heights) else 0.0
