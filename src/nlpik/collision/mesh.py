"""Triangle meshes of capsules for pictures (numpy only): a cylinder with two hemispheres."""

from __future__ import annotations

import numpy as np


def capsule_mesh(a, b, radius: float, around: int = 12, rings: int = 3):
    """(points (k, 3), VTK faces) of the capsule a–b of ``radius`` [m]: ``around`` points per
    circle, ``rings`` circles per hemisphere (a sphere when a = b)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    axis = b - a
    length = np.linalg.norm(axis)
    z = axis / length if length > 1e-12 else np.array([0.0, 0.0, 1.0])
    helper = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = np.cross(z, helper)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    phi = np.linspace(0, 2 * np.pi, around, endpoint=False)
    circle = np.cos(phi)[:, None] * x + np.sin(phi)[:, None] * y
    # latitudes from the bottom pole to the top pole; the two equators sit at a and at b
    lat = np.concatenate(
        [np.linspace(-np.pi / 2, 0, rings + 1)[1:], np.linspace(0, np.pi / 2, rings + 1)[:-1]]
    )
    rows = []
    for k, t in enumerate(lat):
        centre = a if k < rings else b
        rows.append(centre + radius * (np.cos(t) * circle + np.sin(t) * z))
    points = np.vstack([a - radius * z, *rows, b + radius * z])
    n, faces = len(rows), []
    for k in range(n - 1):
        for i in range(around):
            j = (i + 1) % around
            p, q = 1 + k * around, 1 + (k + 1) * around
            faces += [4, p + i, p + j, q + j, q + i]
    top = len(points) - 1
    for i in range(around):
        j = (i + 1) % around
        faces += [3, 0, 1 + j, 1 + i, 3, top, 1 + (n - 1) * around + i, 1 + (n - 1) * around + j]
    return points, np.array(faces)
