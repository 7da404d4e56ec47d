"""Quaternions ``(w, x, y, z)`` on batched numpy arrays, from the seed's formulas.

For p = (θ, u) and q = (φ, v) the seed writes

* sum      p + q = (θ + φ, u + v)
* product  pq = (θφ − u·v, θv + φu + u×v)
* norm     |p| = sqrt(θ² + u·u)

and the rotation by angle θ about unit axis n is p = (cos θ/2, sin θ/2 n).  Every function takes
arrays of shape ``(..., 4)`` (vectors ``(..., 3)``) and broadcasts over the leading axes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nlpik.errors import SpatialError

Array = NDArray[np.float64]

_EPS = 1e-12


def as_quat(q: ArrayLike) -> Array:
    """``q`` as a float array of quaternions (last axis 4, (w, x, y, z)), or a SpatialError."""
    a = np.asarray(q, dtype=float)
    if a.shape[-1:] != (4,):
        raise SpatialError(
            f"a quaternion array must have last axis of length 4 (w, x, y, z); got shape {a.shape}"
        )
    return a


def _v(v: ArrayLike) -> Array:
    a = np.asarray(v, dtype=float)
    if a.shape[-1:] != (3,):
        raise SpatialError(f"a vector array must have last axis of length 3; got shape {a.shape}")
    return a


def quat_identity(shape: tuple[int, ...] = ()) -> Array:
    """The identity rotation (1, 0, 0, 0), broadcast to ``shape + (4,)``."""
    out = np.zeros(shape + (4,))
    out[..., 0] = 1.0
    return out


def quat_add(p: ArrayLike, q: ArrayLike) -> Array:
    """The seed's sum p + q = (θ + φ, u + v)."""
    return as_quat(p) + as_quat(q)


def quat_multiply(p: ArrayLike, q: ArrayLike) -> Array:
    """The Hamilton product pq = (θφ − u·v, θv + φu + u×v); composes rotations (p after q)."""
    p, q = as_quat(p), as_quat(q)
    theta, u = p[..., :1], p[..., 1:]
    phi, v = q[..., :1], q[..., 1:]
    w = theta * phi - np.sum(u * v, axis=-1, keepdims=True)
    xyz = theta * v + phi * u + np.cross(u, v)
    return np.concatenate([w, xyz], axis=-1)


def quat_norm(q: ArrayLike) -> Array:
    """|q| = sqrt(θ² + u·u), shape ``(...)``."""
    return np.linalg.norm(as_quat(q), axis=-1)


def quat_normalize(q: ArrayLike) -> Array:
    """The unit quaternion q / |q|; raises on a zero quaternion, which represents no rotation."""
    q = as_quat(q)
    n = quat_norm(q)[..., None]
    if np.any(n < _EPS):
        raise SpatialError("cannot normalise a zero quaternion")
    return q / n


def quat_conjugate(q: ArrayLike) -> Array:
    """(θ, −u)."""
    q = as_quat(q)
    return np.concatenate([q[..., :1], -q[..., 1:]], axis=-1)


def quat_inverse(q: ArrayLike) -> Array:
    """q⁻¹ = conj(q) / |q|², so that q q⁻¹ = (1, 0, 0, 0)."""
    q = as_quat(q)
    n2 = np.sum(q * q, axis=-1, keepdims=True)
    if np.any(n2 < _EPS):
        raise SpatialError("a zero quaternion has no inverse")
    return quat_conjugate(q) / n2


def quat_rotate(q: ArrayLike, r: ArrayLike) -> Array:
    """Rotate vector(s) r by unit quaternion(s) q: the vector part of q (0, r) q⁻¹."""
    q, r = as_quat(q), _v(r)
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * np.cross(u, r)
    return r + w * t + np.cross(u, t)


def quat_from_axis_angle(axis: ArrayLike, angle: ArrayLike) -> Array:
    """(cos θ/2, sin θ/2 n) for axis n (normalised here) and angle θ [rad]."""
    axis = _v(axis)
    n = np.linalg.norm(axis, axis=-1, keepdims=True)
    if np.any(n < _EPS):
        raise SpatialError("a rotation axis must be non-zero")
    half = 0.5 * np.asarray(angle, dtype=float)[..., None]
    return np.concatenate([np.cos(half) * np.ones_like(n), np.sin(half) * axis / n], axis=-1)


def quat_to_axis_angle(q: ArrayLike) -> tuple[Array, Array]:
    """Unit axis ``(..., 3)`` and angle ``(...)`` in [0, π] of unit quaternion(s) q.

    Near the identity the axis is undefined; (1, 0, 0) is returned there with angle 0.
    """
    q = quat_normalize(q)
    q = np.where(q[..., :1] < 0, -q, q)  # the same rotation, angle in [0, π]
    s = np.linalg.norm(q[..., 1:], axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 0])
    safe = np.where(s[..., None] > _EPS, s[..., None], 1.0)
    axis = np.where(s[..., None] > _EPS, q[..., 1:] / safe, np.array([1.0, 0.0, 0.0]))
    return axis, angle


def quat_to_matrix(q: ArrayLike) -> Array:
    """The seed's matrix M (upper-left 3×3 block), shape ``(..., 3, 3)``,
    for unit q = (s, x, y, z)."""
    q = as_quat(q)
    s, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    rows = [
        [1 - 2 * (y * y + z * z), 2 * x * y - 2 * s * z, 2 * s * y + 2 * x * z],
        [2 * x * y + 2 * s * z, 1 - 2 * (x * x + z * z), -2 * s * x + 2 * y * z],
        [-2 * s * y + 2 * x * z, 2 * s * x + 2 * y * z, 1 - 2 * (x * x + y * y)],
    ]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def quat_to_matrix4(q: ArrayLike) -> Array:
    """The seed's homogeneous 4×4 M (rotation block, M33 = 1), shape ``(..., 4, 4)``."""
    R = quat_to_matrix(q)
    M = np.zeros(R.shape[:-2] + (4, 4))
    M[..., :3, :3] = R
    M[..., 3, 3] = 1.0
    return M


def quat_from_matrix(M: ArrayLike) -> Array:
    """Unit quaternion of rotation matrix M, ``(..., 3, 3)`` or ``(..., 4, 4)``, with w ≥ 0.

    Uses the seed's formula ``s = sqrt(M00 + M11 + M22 + M33)/2, x = (M21 − M12)/4s,
    y = (M02 − M20)/4s, z = (M10 − M01)/4s`` where s is well away from 0, and otherwise the
    robust branch on the largest diagonal term (Shepperd), so every rotation converts.
    """
    M = np.asarray(M, dtype=float)
    if M.shape[-2:] not in ((3, 3), (4, 4)):
        raise SpatialError(
            f"a rotation matrix must be (..., 3, 3) or (..., 4, 4); got shape {M.shape}"
        )
    R = M[..., :3, :3]
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    trace4 = m00 + m11 + m22 + 1.0  # M00 + M11 + M22 + M33
    cands = np.stack(
        [
            # seed branch: s dominant
            np.stack(
                [
                    trace4,
                    R[..., 2, 1] - R[..., 1, 2],
                    R[..., 0, 2] - R[..., 2, 0],
                    R[..., 1, 0] - R[..., 0, 1],
                ],
                -1,
            ),
            # x dominant
            np.stack(
                [
                    R[..., 2, 1] - R[..., 1, 2],
                    1 + m00 - m11 - m22,
                    R[..., 0, 1] + R[..., 1, 0],
                    R[..., 0, 2] + R[..., 2, 0],
                ],
                -1,
            ),
            # y dominant
            np.stack(
                [
                    R[..., 0, 2] - R[..., 2, 0],
                    R[..., 0, 1] + R[..., 1, 0],
                    1 - m00 + m11 - m22,
                    R[..., 1, 2] + R[..., 2, 1],
                ],
                -1,
            ),
            # z dominant
            np.stack(
                [
                    R[..., 1, 0] - R[..., 0, 1],
                    R[..., 0, 2] + R[..., 2, 0],
                    R[..., 1, 2] + R[..., 2, 1],
                    1 - m00 - m11 + m22,
                ],
                -1,
            ),
        ],
        axis=-2,
    )
    # Each candidate row equals 4·q_k·q for its dominant component k; pick the largest q_k².
    diag = np.stack([trace4, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    k = np.argmax(diag, axis=-1)
    row = np.take_along_axis(cands, k[..., None, None], axis=-2)[..., 0, :]
    q = row / np.linalg.norm(row, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def quat_from_rpy(roll: ArrayLike, pitch: ArrayLike, yaw: ArrayLike) -> Array:
    """URDF roll-pitch-yaw [rad]: R = Rz(yaw) Ry(pitch) Rx(roll) (fixed axes x, y, z)."""
    qx = quat_from_axis_angle([1.0, 0.0, 0.0], roll)
    qy = quat_from_axis_angle([0.0, 1.0, 0.0], pitch)
    qz = quat_from_axis_angle([0.0, 0.0, 1.0], yaw)
    return quat_multiply(qz, quat_multiply(qy, qx))


def rotation_angle_between(p: ArrayLike, q: ArrayLike) -> Array:
    """Geodesic angle [rad] in [0, π] between the rotations of unit quaternions p and q.

    The relative rotation r = p⁻¹q = (p·q, w_p u_q − w_q u_p − u_p × u_q) has angle
    2 atan2(|vec r|, |p·q|): accurate to round-off near 0 and near π, where 2 arccos|p·q| loses
    half the digits (10 % wrong at 1e-7 rad, 0 below 1e-8).
    """
    p, q = quat_normalize(p), quat_normalize(q)
    wp, up = p[..., :1], p[..., 1:]
    wq, uq = q[..., :1], q[..., 1:]
    vec = wp * uq - wq * up - np.cross(up, uq)
    d = np.abs(np.sum(p * q, axis=-1))
    return 2.0 * np.arctan2(np.linalg.norm(vec, axis=-1), d)
