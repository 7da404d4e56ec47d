"""Frames that follow a path: an object's orientation taken from the path instead of keys.

* ``rmf`` — rotation-minimising frames by the double reflection method (Wang, Jüttler, Zheng &
  Liu, "Computation of rotation minimizing frames", ACM TOG 27(1), 2008): the frame's first
  axis is the unit tangent and the other two do not twist about it (the frame's angular velocity
  has no tangential component), so a body riding the path does not roll.
* ``up`` — the tangent-aligned frame that keeps a fixed ``up`` direction in the plane of its
  first and third axes (a camera's look-at frame): it rolls where the path turns and is
  undefined where the tangent is parallel to ``up`` (an error).

Frames are rotation matrices ``(N, 3, 3)`` whose columns are (tangent, normal, binormal).
RMFs are computed along increasing u with ``substeps`` extra reflections between the given
parameters, so their accuracy does not depend on the frame rate.
"""

from __future__ import annotations

import numpy as np

from nlpik.errors import MotionError, choices

FRAME_METHODS: tuple[str, ...] = ("rmf", "up")


def _unit(v: np.ndarray, what: str) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    if np.any(n < 1e-12):
        raise MotionError(
            f"{what}: the path's tangent vanishes (a cusp or a repeated point); "
            "frames need a non-zero tangent"
        )
    return v / n


def _first_normal(t0: np.ndarray, up: np.ndarray) -> np.ndarray:
    r = up - (up @ t0) * t0
    if np.linalg.norm(r) < 1e-9:  # tangent along up: any perpendicular will do
        e = np.eye(3)[int(np.argmin(np.abs(t0)))]
        r = e - (e @ t0) * t0
    return r / np.linalg.norm(r)


def path_frames(path, u, method: str = "rmf", up=(0.0, 0.0, 1.0), substeps: int = 8) -> np.ndarray:
    """Frames ``(N, 3, 3)`` (columns tangent, normal, binormal) at increasing parameters ``u`` (N,).

    Args:
        path: anything with ``value(u)`` and ``derivative(u)`` (a MotionPath).
        u: non-decreasing parameters.
        method: ``rmf`` (default) or ``up``.
        up: the up direction: the first RMF normal is ``up`` made perpendicular to the tangent;
            the ``up`` method keeps it in every frame.
        substeps: extra RMF reflections between consecutive parameters.

    Raises:
        MotionError: an unknown method, decreasing u, a vanishing tangent, a tangent along ``up``
            (``up`` method).
    """
    if method not in FRAME_METHODS:
        raise MotionError(f"frames: unknown method {method!r}; valid: {choices(FRAME_METHODS)}")
    u = np.asarray(u, dtype=float).ravel()
    if np.any(np.diff(u) < 0):
        raise MotionError("frames: parameters u must not decrease")
    up = np.asarray(up, dtype=float)
    if method == "up":
        t = _unit(path.derivative(u), "frames")
        b = np.cross(t, up)
        if np.any(np.linalg.norm(b, axis=-1) < 1e-9):
            raise MotionError(
                "frames: the tangent is parallel to up somewhere; the 'up' frame is undefined "
                "there (use method 'rmf')"
            )
        b = b / np.linalg.norm(b, axis=-1, keepdims=True)
        n = np.cross(b, t)
        return np.stack([t, n, b], axis=-1)
    # RMF: reflect along a fine grid that contains every requested u
    k = max(int(substeps), 0) + 1
    fine = np.concatenate(
        [np.linspace(a, b, k, endpoint=False) for a, b in zip(u[:-1], u[1:], strict=False)]
        + [u[-1:]]
    )
    x = path.value(fine)
    t = _unit(path.derivative(fine), "frames")
    r = np.empty_like(t)
    r[0] = _first_normal(t[0], up)
    for i in range(len(fine) - 1):
        v1 = x[i + 1] - x[i]
        c1 = v1 @ v1
        if c1 < 1e-30:  # no motion between the two parameters: keep the frame
            rl, tl = r[i], t[i]
        else:
            rl = r[i] - (2.0 / c1) * (v1 @ r[i]) * v1
            tl = t[i] - (2.0 / c1) * (v1 @ t[i]) * v1
        v2 = t[i + 1] - tl
        c2 = v2 @ v2
        r_next = rl if c2 < 1e-30 else rl - (2.0 / c2) * (v2 @ rl) * v2
        r_next = r_next - (r_next @ t[i + 1]) * t[i + 1]
        r[i + 1] = r_next / np.linalg.norm(r_next)
    pick = np.arange(len(u)) * k
    t, r = t[pick], r[pick]
    return np.stack([t, r, np.cross(t, r)], axis=-1)
