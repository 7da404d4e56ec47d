"""Orientation inbetweening: slerp between keyframe quaternions, squad for sequences.

Keys are unit quaternions q_0 … q_{K−1} (w, x, y, z); an inbetween is asked for at a key
parameter κ ∈ [0, K − 1] (segment i = ⌊κ⌋, local u = κ − i).  ``slerp`` is the seed's formula
on each segment (continuous, constant angular velocity within a segment); ``squad`` is
Shoemake's spline through the keys, C¹ in time when given the key times (its inner control points
scaled by the neighbouring intervals), both from :mod:`nlpik.spatial`.

How κ follows time: :func:`key_parameter` maps times to κ with the velocity curve easing each
segment between consecutive key times (keys are hit exactly at their times, as in an animation
program's F-curves); :func:`key_parameter_on_path` puts the keys at the through-points of a path
so an object's orientation keys ride along with its position keys, timed by the same velocity
curve as its motion along the path.

For comparison only (labelled as such in every plot and table): :func:`matrix_lerp`
interpolates rotation matrices entry by entry (not a rotation in between: the body shrinks) and
:func:`euler_lerp` interpolates Euler angles (a rotation, but with uneven angular velocity).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from nlpik.errors import MotionError, choices
from nlpik.motion.velocity import VelocityCurve
from nlpik.spatial import quat_normalize, quat_to_matrix, slerp, squad

ROTATION_METHODS: tuple[str, ...] = ("squad", "slerp")
COMPARISON_METHODS: tuple[str, ...] = ("matrix-lerp (comparison)", "euler-lerp (comparison)")


def consistent_signs(quats) -> np.ndarray:
    """Keys ``(K, 4)`` with each on the hemisphere of the one before (q and −q are one rotation)."""
    q = quat_normalize(np.array(quats, dtype=float))
    for i in range(1, len(q)):
        if q[i - 1] @ q[i] < 0:
            q[i] = -q[i]
    return q


def interpolate_keys(quats, kappa, method: str = "squad", key_times=None) -> np.ndarray:
    """Inbetweens ``kappa.shape + (4,)`` of keys ``(K, 4)`` at key parameters κ ∈ [0, K − 1].

    With ``key_times`` (K,) increasing [s], key segment i spans h_i = t_{i+1} − t_i of time and
    κ = i + u stands for t_i + u h_i: squad's inner control points are then scaled by the
    neighbouring intervals, so the angular velocity is continuous across keys in *time* however
    unevenly they are spaced (:mod:`nlpik.spatial.squad`); without them keys are evenly spaced.

    Raises:
        MotionError: an unknown method.
    """
    if method not in ROTATION_METHODS:
        raise MotionError(
            f"rotation: unknown method {method!r}; valid: {choices(ROTATION_METHODS)}"
        )
    q = consistent_signs(quats)
    kappa = np.clip(np.asarray(kappa, dtype=float), 0.0, len(q) - 1)
    if len(q) == 1:
        return np.broadcast_to(q[0], kappa.shape + (4,)).copy()
    if method == "squad":
        if key_times is None:
            return squad(q, kappa)
        kt = np.asarray(key_times, dtype=float)
        i = np.clip(np.floor(kappa).astype(int), 0, len(q) - 2)
        return squad(q, kt[i] + (kappa - i) * (kt[i + 1] - kt[i]), kt)
    i = np.clip(np.floor(kappa).astype(int), 0, len(q) - 2)
    return slerp(q[i], q[i + 1], kappa - i)


def key_parameter(key_times, t, velocity: VelocityCurve) -> np.ndarray:
    """κ at times ``t`` for keys at increasing ``key_times`` (K,).

    κ = i + σ((t − t_i)/(t_{i+1} − t_i)) on segment i.

    Times before the first key give 0, after the last K − 1.
    """
    kt = np.asarray(key_times, dtype=float)
    t = np.asarray(t, dtype=float)
    if len(kt) == 1:
        return np.zeros_like(t)
    i = np.clip(np.searchsorted(kt, t, side="right") - 1, 0, len(kt) - 2)
    local = np.clip((t - kt[i]) / (kt[i + 1] - kt[i]), 0.0, 1.0)
    return i + velocity.fraction(local)


def key_parameter_on_path(path, u, n_keys: int) -> np.ndarray:
    """κ at path parameters u for keys at the path's through-points.

    The keys sit at the path's breaks when it has ``n_keys`` of them, else at ``n_keys`` evenly
    spaced parameters.
    """
    b = np.asarray(path.breaks, dtype=float)
    if len(b) != n_keys:
        b = np.linspace(b[0], b[-1], n_keys)
    return np.interp(np.asarray(u, dtype=float), b, np.arange(n_keys, dtype=float))


def matrix_lerp(quats, kappa) -> np.ndarray:
    """(comparison) Entry-wise lerp of the keys' rotation matrices, ``(..., 3, 3)``."""
    R = quat_to_matrix(quat_normalize(np.asarray(quats, dtype=float)))
    kappa = np.clip(np.asarray(kappa, dtype=float), 0.0, len(R) - 1)
    i = np.clip(np.floor(kappa).astype(int), 0, max(len(R) - 2, 0))
    if len(R) == 1:
        return np.broadcast_to(R[0], kappa.shape + (3, 3)).copy()
    w = (kappa - i)[..., None, None]
    return (1.0 - w) * R[i] + w * R[i + 1]


def euler_lerp(quats, kappa, seq: str = "ZYX") -> np.ndarray:
    """(comparison) Linear interpolation of the keys' Euler angles, as quaternions ``(..., 4)``.

    ``seq`` is a scipy sequence (upper case: intrinsic); angles are unwrapped between keys.
    """
    q = quat_normalize(np.asarray(quats, dtype=float))
    ang = Rotation.from_quat(np.concatenate([q[:, 1:], q[:, :1]], axis=1)).as_euler(seq)
    ang = np.unwrap(ang, axis=0)
    kappa = np.clip(np.asarray(kappa, dtype=float), 0.0, len(q) - 1)
    if len(q) == 1:
        a = np.broadcast_to(ang[0], kappa.shape + (3,))
    else:
        i = np.clip(np.floor(kappa).astype(int), 0, len(q) - 2)
        w = (kappa - i)[..., None]
        a = (1.0 - w) * ang[i] + w * ang[i + 1]
    xyzw = Rotation.from_euler(seq, a.reshape(-1, 3)).as_quat().reshape(a.shape[:-1] + (4,))
    return np.concatenate([xyzw[..., 3:], xyzw[..., :3]], axis=-1)


def angular_speed(R: np.ndarray, dt: float) -> np.ndarray:
    """|ω| [rad/s] between consecutive matrices ``(N, 3, 3)`` taken ``dt`` apart, ``(N − 1,)``.

    Matrices that are not rotations (matrix lerp) are first replaced by their nearest rotation
    (the orthogonal polar factor), so the spin is measured apart from the shrinking.
    """
    U, _, Vt = np.linalg.svd(R)
    Q = U @ Vt
    rel = np.einsum("nji,njk->nik", Q[:-1], Q[1:])  # Rₖᵀ Rₖ₊₁
    cos = np.clip((np.trace(rel, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    return np.arccos(cos) / dt
