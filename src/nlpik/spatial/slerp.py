"""Spherical linear interpolation as the seed writes it (squad: :mod:`nlpik.spatial.squad`).

    slerp(p, q, u) = p sin((1 − u)Ω) / sin Ω + q sin(Ωu) / sin Ω,   0 ≤ u ≤ 1

for unit quaternions p and q separated by angle Ω (cos Ω = p·q).  q and −q are the same rotation,
so q is flipped when p·q < 0 to take the shorter arc; as Ω → 0 the formula becomes 0/0 and
normalised linear interpolation (its limit) is used.  As Ω → π (q ≈ −p, only with
``shortest=False``) it becomes 0/0 too, and the great circle through p and q is then fixed by the
part of q orthogonal to p; for q = −p (to round-off: |q − (p·q)p| < 1e-10), where every great
circle through p passes −p, the path is p·exp(πu i): a full turn about the body x axis, the same
rotation at both ends.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from nlpik.spatial.quaternion import Array, quat_normalize

_NLERP_BELOW = 1e-6  # Ω [rad] below which sin Ω is too small to divide by
_HALF_TURN_WITHIN = 1e-6  # π − Ω [rad] within which the circle is taken from q's orthogonal part
_ORTHOGONAL_LOST = 1e-10  # |q − (p·q)p| below which that part is round-off, not a direction


def slerp(p: ArrayLike, q: ArrayLike, u: ArrayLike, shortest: bool = True) -> Array:
    """Interpolate unit quaternions p → q at parameter(s) u ∈ [0, 1].

    Shapes broadcast: p, q ``(..., 4)`` and u ``(...)``; the result is ``(..., 4)``.
    """
    p, q = quat_normalize(p), quat_normalize(q)
    u = np.asarray(u, dtype=float)[..., None]
    dot = np.sum(p * q, axis=-1, keepdims=True)
    if shortest:
        q = np.where(dot < 0, -q, q)
        dot = np.abs(dot)
    omega = np.arccos(np.clip(dot, -1.0, 1.0))
    small = omega < _NLERP_BELOW
    half_turn = omega > np.pi - _HALF_TURN_WITHIN
    sin_omega = np.where(small | half_turn, 1.0, np.sin(omega))
    a = np.where(small, 1.0 - u, np.sin((1.0 - u) * omega) / sin_omega)
    b = np.where(small, u, np.sin(omega * u) / sin_omega)
    out = a * p + b * q
    if np.any(half_turn):
        out = np.where(half_turn, _half_turn(p, q, dot, u), out)
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def _half_turn(p: Array, q: Array, dot: Array, u: Array) -> Array:
    """Slerp near Ω = π: cos(Ωu) p + sin(Ωu) r, nothing divided by sin Ω ≈ 0.

    r is the unit part of q orthogonal to p and Ω = atan2(|q⊥|, p·q): the seed's formula
    rewritten.  Where q⊥ is lost in round-off (|q⊥| < 1e-10: q = −p to 1e-10, its direction
    noise) r = p·(0, 1, 0, 0) = (−x, w, z, −y), orthogonal to p; the path then ends within |q⊥|
    of q.
    """
    perp = q - dot * p
    s = np.linalg.norm(perp, axis=-1, keepdims=True)
    w, x, y, z = p[..., :1], p[..., 1:2], p[..., 2:3], p[..., 3:4]
    fixed = np.concatenate([-x, w, z, -y], axis=-1)
    kept = s > _ORTHOGONAL_LOST
    r = np.where(kept, perp / np.where(kept, s, 1.0), fixed)
    omega = np.arctan2(s, dot)
    return np.cos(omega * u) * p + np.sin(omega * u) * r
