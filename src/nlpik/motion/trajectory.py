"""The seed's inbetweening along a path.

For a frame at time t,

1. find the distance s travelled at t from the velocity curve V: s = L σ(t / T);
2. measure s along the motion path Q(u) to find u (the arc-length table's u(s));
3. substitute u into Q(u) to find the position;
4. render (the caller: a clip, a video).

:class:`PathMotion` does steps 1–3.  ``naive_parameter`` is the comparison that skips the arc
length (u = σ(t / T)): on a path whose parameter is not proportional to arc length the speed then
varies even under a constant velocity curve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nlpik.errors import MotionError
from nlpik.motion.arclength import ArcLengthTable, arc_length_table
from nlpik.motion.paths import MotionPath
from nlpik.motion.velocity import VelocityCurve


@dataclass(frozen=True, eq=False)
class PathMotion:
    """A point moving along ``path`` under ``velocity`` in ``duration`` seconds.

    Attributes:
        path: the motion path Q(u).
        velocity: the normalised velocity curve σ(τ).
        duration: T [s] > 0; the path is covered from t = 0 to t = T (held at its ends outside).
        table: the path's arc-length table.
    """

    path: MotionPath
    velocity: VelocityCurve
    duration: float
    table: ArcLengthTable

    @property
    def length(self) -> float:
        """Path length L [m]."""
        return self.table.length

    def distance(self, t) -> np.ndarray:
        """Step 1: s(t) = L σ(t / T) [m]."""
        return self.length * self.velocity.fraction(np.asarray(t, dtype=float) / self.duration)

    def parameter(self, t) -> np.ndarray:
        """Step 2: u(t) = u(s(t))."""
        return self.table.parameter(self.distance(t))

    def position(self, t) -> np.ndarray:
        """Step 3: Q(u(t)) [m], shape ``t.shape + (3,)``."""
        return self.path.value(self.parameter(t))

    def speed(self, t) -> np.ndarray:
        """The intended speed ds/dt = (L / T) σ'(t / T) [m/s]."""
        return (
            self.length
            / self.duration
            * self.velocity.rate(np.asarray(t, dtype=float) / self.duration)
        )

    def tangent(self, t) -> np.ndarray:
        """Unit tangent dQ/du / |dQ/du| at time t, shape ``t.shape + (3,)``."""
        d = self.path.derivative(self.parameter(t))
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def naive_parameter(self, t) -> np.ndarray:
        """The comparison without arc length: u = σ(t / T) on the path's parameter range."""
        b = self.path.breaks
        return b[0] + (b[-1] - b[0]) * self.velocity.fraction(
            np.asarray(t, dtype=float) / self.duration
        )


def path_motion(
    path: MotionPath,
    velocity: VelocityCurve,
    duration: float,
    tol: float = 1e-12,
    what: str = "path",
) -> PathMotion:
    """A :class:`PathMotion`; builds the arc-length table to relative tolerance ``tol``.

    Raises:
        MotionError: a non-positive or non-finite duration.
    """
    if not (np.isfinite(duration) and duration > 0):
        raise MotionError(
            f"{what}: duration must be a positive number of seconds; got {duration!r}"
        )
    return PathMotion(path, velocity, float(duration), arc_length_table(path, tol=tol))


def frame_times(duration: float, fps: float, what: str = "motion") -> np.ndarray:
    """Times of the frames of a clip [s].

    0, 1/fps, ... up to ``duration`` (included when it falls on a frame, within 1e-9 s).

    Raises:
        MotionError: a non-positive duration or fps.
    """
    if not (np.isfinite(duration) and duration > 0):
        raise MotionError(
            f"{what}.duration: must be a positive number of seconds; got {duration!r}"
        )
    if not (np.isfinite(fps) and fps > 0):
        raise MotionError(
            f"{what}.fps: must be a positive number of frames per second; got {fps!r}"
        )
    n = int(np.floor(duration * fps + 1e-9)) + 1
    return np.arange(n) / float(fps)
