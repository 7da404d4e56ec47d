"""Shoemake's squad through rotation keys, C¹ in time for keys at any times.

On the segment from key q_i (time t_i) to q_{i+1} (time t_{i+1}), u = (t − t_i)/h_i with
h_i = t_{i+1} − t_i:

    squad(u) = slerp(slerp(q_i, q_{i+1}, u), slerp(a_i, b_{i+1}, u), 2u(1 − u))

where a_i is key i's inner control point leaving it and b_{i+1} key i+1's arriving.  With
L_{i,j} = log(q_i⁻¹ q_j) (pure quaternions, half angles) the derivative in u is exactly

    at u = 0:  q_i (L_{i,i+1} + 2 log(q_i⁻¹ a_i))
    at u = 1:  q_{i+1} (−L_{i+1,i} − 2 log(q_{i+1}⁻¹ b_{i+1}))

so the control points set each key's tangent.  Key i gets one velocity v_i per unit time (in its
own frame), the weighted mean of the slopes to its neighbours that is the derivative of the
parabola through the three keys' logarithms (Bessel's tangent):

    v_i = (h_{i−1} d⁺ + h_i d⁻)/(h_{i−1} + h_i),   d⁺ = L_{i,i+1}/h_i,   d⁻ = −L_{i,i−1}/h_{i−1}

and its two control points carry that velocity into the segments on either side, each scaled
by its own interval (tangent h_i v_i leaving, h_{i−1} v_i arriving):

    a_i = q_i exp((h_i v_i − L_{i,i+1})/2),   b_i = q_i exp((−L_{i,i−1} − h_{i−1} v_i)/2)

so the angular velocity is the same either side of every interior key, whatever the spacing.
For evenly spaced keys a_i = b_i = q_i exp(−(L_{i,i+1} + L_{i,i−1})/4), Shoemake's control point,
and this is his squad.  End keys are their own control points.  Checked in the tests against
scipy's ``RotationSpline``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from nlpik.errors import SpatialError
from nlpik.spatial.quaternion import Array, as_quat, quat_conjugate, quat_multiply, quat_normalize
from nlpik.spatial.slerp import slerp


def _log_unit(q: Array) -> Array:
    """Pure-quaternion logarithm (0, θ/2 n) of unit q (w ≥ 0 is not required)."""
    w = np.clip(q[..., :1], -1.0, 1.0)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    half = np.arctan2(s, w)
    scale = np.where(s > 1e-12, half / np.where(s > 1e-12, s, 1.0), 1.0)
    return np.concatenate([np.zeros_like(w), scale * v], axis=-1)


def _exp_pure(r: Array) -> Array:
    v = r[..., 1:]
    a = np.linalg.norm(v, axis=-1, keepdims=True)
    sinc = np.where(a > 1e-12, np.sin(a) / np.where(a > 1e-12, a, 1.0), 1.0)
    return np.concatenate([np.cos(a), sinc * v], axis=-1)


def _keys(keys: ArrayLike) -> Array:
    """Unit keys ``(n, 4)``, each on the hemisphere of the one before (q and −q are one
    rotation)."""
    q = quat_normalize(np.array(as_quat(keys), dtype=float))
    for i in range(1, len(q)):
        if np.dot(q[i - 1], q[i]) < 0:
            q[i] = -q[i]
    return q


def _times(times: ArrayLike | None, n: int) -> Array:
    if times is None:
        return np.arange(n, dtype=float)
    t = np.asarray(times, dtype=float).ravel()
    if t.shape != (n,):
        raise SpatialError(f"squad: {n} keys need {n} key times; got {t.size}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise SpatialError(f"squad: key times must be finite and increasing; got {t.tolist()}")
    return t


def squad_tangent_controls(keys: ArrayLike, times: ArrayLike | None = None) -> tuple[Array, Array]:
    """The inner control points ``(a, b)``, each ``(n, 4)``: ``a[i]`` leaves key i, ``b[i]``
    arrives at it (see the module docstring); ``times`` (n,) increasing [s], default 0..n−1."""
    q = _keys(keys)
    t = _times(times, len(q))
    a, b = q.copy(), q.copy()
    for i in range(1, len(q) - 1):
        h0, h1 = t[i] - t[i - 1], t[i + 1] - t[i]
        inv = quat_conjugate(q[i])
        up = _log_unit(quat_multiply(inv, q[i + 1]))
        down = _log_unit(quat_multiply(inv, q[i - 1]))
        v = (h0 * up / h1 - h1 * down / h0) / (h0 + h1)
        a[i] = quat_multiply(q[i], _exp_pure((h1 * v - up) / 2.0))
        b[i] = quat_multiply(q[i], _exp_pure((-down - h0 * v) / 2.0))
    return a, b


def squad_control_points(keys: ArrayLike) -> Array:
    """Shoemake's inner control points s_i for evenly spaced keys q_0..q_{n-1}, shape ``(n, 4)``.

    s_i = q_i exp(−(log(q_i⁻¹ q_{i+1}) + log(q_i⁻¹ q_{i−1})) / 4), with the end keys as their own
    control points.  Keys are first made sign-consistent (each on the hemisphere of the last).
    For keys at uneven times see :func:`squad_tangent_controls`.
    """
    return squad_tangent_controls(keys)[0]


def squad(keys: ArrayLike, t: ArrayLike, times: ArrayLike | None = None) -> Array:
    """Interpolation through keys q_0..q_{n-1} at time(s) ``t``, C¹ in time.

    Args:
        keys: ``(n, 4)`` unit quaternions, n ≥ 2.
        t: where to evaluate: times in [times[0], times[-1]] (clipped to it); without ``times``
            the global parameter in [0, n − 1] (key i at i).
        times: ``(n,)`` increasing key times [s]; None for evenly spaced keys (Shoemake's squad).

    Returns:
        ``t.shape + (4,)`` unit quaternions; the angular velocity is continuous across every
        interior key for any spacing of the key times.
    """
    q = _keys(keys)
    if len(q) < 2:
        raise SpatialError(f"squad needs at least two keys; got {len(q)}")
    kt = _times(times, len(q))
    a, b = squad_tangent_controls(q, kt)
    t = np.asarray(t, dtype=float)
    i = np.clip(np.searchsorted(kt, t, side="right") - 1, 0, len(q) - 2)
    u = np.clip((t - kt[i]) / (kt[i + 1] - kt[i]), 0.0, 1.0)
    p = slerp(q[i], q[i + 1], u, shortest=False)
    c = slerp(a[i], b[i + 1], u, shortest=False)
    return slerp(p, c, 2.0 * u * (1.0 - u), shortest=False)
