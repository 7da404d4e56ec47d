"""Rotation about an axis (Rodrigues' formula), numeric.

R(n, θ) = cos θ I + sin θ [n]× + (1 − cos θ) n nᵀ for a unit axis n.  The symbolic form used by
the forward kinematics is :func:`nlpik.spatial.symbolic.axis_angle_matrix_sym`.
"""

from __future__ import annotations

import math

import numpy as np


def axis_angle_matrix(axis, angle: float) -> np.ndarray:
    """The 3×3 rotation by ``angle`` [rad] about the unit ``axis`` (3,)."""
    return np.array(axis_angle_rows(axis, angle))


def axis_angle_rows(axis, angle: float) -> list[list[float]]:
    """:func:`axis_angle_matrix` as nested lists of floats, for scalar Python loops where a numpy
    array per call would cost more than the arithmetic."""
    x, y, z = float(axis[0]), float(axis[1]), float(axis[2])
    c, s = math.cos(angle), math.sin(angle)
    C = 1.0 - c
    return [
        [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
        [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
        [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
    ]
