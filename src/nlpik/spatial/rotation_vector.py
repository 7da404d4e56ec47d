"""Rotation vectors (the exponential map of SO(3)), numeric.

A rotation vector v = θ n (angle θ [rad] about the unit axis n) gives R = exp([v]×).  Every
rotation has one with |v| ≤ π (two at |v| = π, the identity's is 0); the map is smooth and
regular for |v| < 2π, so a rotation vector has no gimbal lock there — which is why a ball joint's
coordinates are one (:mod:`nlpik.figure.coordinates`).  The symbolic form used by the forward
kinematics is :func:`nlpik.spatial.symbolic.rotvec_matrix_sym`.

Functions take batched arrays ``(..., 3)`` (rotation vectors), ``(..., 4)`` (quaternions
(w, x, y, z)) or ``(..., 3, 3)`` (matrices).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from nlpik.errors import SpatialError
from nlpik.spatial.quaternion import (
    Array,
    as_quat,
    quat_from_matrix,
    quat_normalize,
    quat_to_matrix,
)

_SMALL = 1e-8  # |sin θ/2| below which the log uses its limit 2/w (the next term is O(θ²) ~ 1e-16)


def _vectors(v: ArrayLike) -> Array:
    a = np.asarray(v, dtype=float)
    if a.shape[-1:] != (3,):
        raise SpatialError(
            f"a rotation vector array must have last axis of length 3; got shape {a.shape}"
        )
    return a


def rotvec_to_quat(v: ArrayLike) -> Array:
    """Unit quaternion (cos θ/2, sin(θ/2) n) of rotation vector(s) v = θ n, shape ``(..., 4)``."""
    v = _vectors(v)
    half = 0.5 * np.linalg.norm(v, axis=-1, keepdims=True)
    # sin(h)/h is exact in floating point down to h = 0 but for 0/0 itself
    sinc = np.where(half > 0.0, np.sin(half) / np.where(half > 0.0, half, 1.0), 1.0)
    return np.concatenate([np.cos(half), 0.5 * sinc * v], axis=-1)


def rotvec_from_quat(q: ArrayLike) -> Array:
    """The rotation vector(s) with |v| ≤ π of unit quaternion(s) q (q and −q give the same).

    θ = 2 atan2(|u|, |w|) for q = (w, u): accurate near 0 and near π, where arccos is not.
    """
    q = quat_normalize(as_quat(q))
    q = np.where(q[..., :1] < 0, -q, q)
    w, u = q[..., :1], q[..., 1:]
    s = np.linalg.norm(u, axis=-1, keepdims=True)
    safe = np.where(s > _SMALL, s, 1.0)
    scale = np.where(s > _SMALL, 2.0 * np.arctan2(s, w) / safe, 2.0 / w)
    return scale * u


def rotvec_to_matrix(v: ArrayLike) -> Array:
    """R = exp([v]×), shape ``(..., 3, 3)``."""
    return quat_to_matrix(rotvec_to_quat(v))


def rotvec_from_matrix(R: ArrayLike) -> Array:
    """The rotation vector(s) with |v| ≤ π of rotation matrices ``(..., 3, 3)`` (the log map)."""
    return rotvec_from_quat(quat_from_matrix(R))


def rotvec_nearest(v: ArrayLike, near: ArrayLike) -> Array:
    """The rotation vector of the same rotation as ``v`` that is nearest ``near``.

    The vectors of one rotation θ n are (θ + 2πk) n for integers k (−n is k < 0 beyond the
    origin); the identity's are every 2πk m.  Use it to keep a sequence of joint coordinates
    continuous (a motion converted frame by frame) instead of jumping at |v| = π.
    """
    v, near = np.broadcast_arrays(_vectors(v), _vectors(near))
    theta = np.linalg.norm(v, axis=-1, keepdims=True)
    m = np.linalg.norm(near, axis=-1, keepdims=True)
    identity = theta < 1e-12
    n = np.where(identity, near / np.where(m > 0, m, 1.0), v / np.where(identity, 1.0, theta))
    along = np.sum(n * near, axis=-1, keepdims=True)
    base = np.where(identity, 0.0, theta)
    k = np.round((along - base) / (2.0 * np.pi))
    return (base + 2.0 * np.pi * k) * n
