"""Helpers of the rendering tests: the image size, and world points projected to pixels with the
VTK camera's own view/projection matrices.  A module of its own (not conftest) so that tests
import it by a name no other test folder uses.
"""

from __future__ import annotations

import numpy as np

#: Every rendering test is small: the whole folder should stay well under a minute.
SIZE = (160, 120)


def project(renderer, points) -> np.ndarray:
    """Pixel (column, row) of world points (n, 3) through ``renderer``'s camera, computed from
    VTK's composite projection matrix (view and perspective) — not from nlpik's camera code.
    """
    w, h = renderer.size
    cam = renderer.plotter.renderer.GetActiveCamera()
    m = cam.GetCompositeProjectionTransformMatrix(w / h, -1, 1)
    M = np.array([[m.GetElement(i, j) for j in range(4)] for i in range(4)])
    P = np.c_[np.asarray(points, dtype=float).reshape(-1, 3), np.ones(len(np.atleast_2d(points)))]
    ndc = (M @ P.T).T
    ndc = ndc[:, :3] / ndc[:, 3:4]
    col = (ndc[:, 0] + 1) / 2 * w
    row = (1 - (ndc[:, 1] + 1) / 2) * h
    return np.stack([col, row], axis=1)


def foreground(img: np.ndarray, tol: int = 12) -> np.ndarray:
    """Mask of pixels that are not the white background."""
    return np.any(np.abs(img.astype(int) - 255) > tol, axis=-1)
