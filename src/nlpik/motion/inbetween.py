"""Inbetweening a keyframed figure, joint by joint.

For frame times t, with κ(t) the key parameter (the velocity curve easing each segment between
consecutive key times, :func:`~nlpik.motion.orientation.key_parameter`):

* a 3-DoF revolute joint (axes a₁ ⊥ a₂ ⊥ a₃, every ball joint of the built-in and BVH figures):
  its rotation R(a₁, θ₁) R(a₂, θ₂) R(a₃, θ₃) at each key is a quaternion; the inbetween is
  ``squad`` (default; C¹ in time for keys at any times: the velocity curve's σ'(0) = σ'(1) keeps
  it so across keys) or ``slerp`` of those at κ, converted back to the joint's angles nearest
  the previous frame's (:mod:`nlpik.motion.joint_rotation`) — not a per-angle lerp; a ``ball``
  joint (rotation-vector coordinates) likewise, back through
  :func:`~nlpik.figure.coordinates.ball_coordinates` nearest the previous frame's vector (the
  principal one where that would leave the joint's limits);
* every other coordinate (1- and 2-DoF revolute joints, prismatic joints, and 3-axis joints whose
  axes are not orthogonal in that sense) by a cubic through the key values in warped time
  t_i + σ(…)(t_{i+1} − t_i): ``natural`` (natural cubic spline, default), ``pchip`` (monotone
  between keys, no overshoot) or ``linear`` (for comparison);
* frames at key times are the key poses exactly; before the first key and after the last the
  pose is held.

Limits: an inbetween outside a joint's limits is clamped to them and reported per frame (how many
coordinates, by how much at most).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline, PchipInterpolator

from nlpik.errors import MotionError, choices
from nlpik.figure.coordinates import ball_coordinates
from nlpik.motion.joint_rotation import angles_near, davenport_ok, joint_quat
from nlpik.motion.keyframes import KeyframeSet
from nlpik.motion.orientation import ROTATION_METHODS, interpolate_keys, key_parameter
from nlpik.motion.velocity import VelocityCurve
from nlpik.spatial import quat_to_matrix, rotvec_to_quat

SCALAR_METHODS: tuple[str, ...] = ("natural", "pchip", "linear")


@dataclass(frozen=True, eq=False)
class Inbetweens:
    """Frames of a keyframed figure and what was done to get them.

    Attributes:
        frames: ``(N, dof)`` joint vectors [rad, m], within the limits.
        clamped: ``(N,)`` how many coordinates were clamped to their limits in each frame.
        clamp_amount: ``(N,)`` the largest clamp in each frame [rad or m] (0 where none).
        clamped_coordinates: names of the coordinates clamped somewhere.
        methods: joint name → how it was inbetweened (``squad``, ``slerp``, ``natural``, ...).
        notes: sentences for the clip summary (fallbacks, clamps).
    """

    frames: np.ndarray
    clamped: np.ndarray
    clamp_amount: np.ndarray
    clamped_coordinates: tuple[str, ...]
    methods: dict
    notes: tuple[str, ...]


def _scalar(times: np.ndarray, values: np.ndarray, tw: np.ndarray, method: str) -> np.ndarray:
    if len(times) == 1:
        return np.broadcast_to(values[0], (len(tw),) + values.shape[1:]).copy()
    if method == "linear" or len(times) == 2:
        return np.stack(
            [np.interp(tw, times, values[:, c]) for c in range(values.shape[1])], axis=1
        )
    if method == "pchip":
        return PchipInterpolator(times, values)(tw)
    return CubicSpline(times, values, bc_type="natural")(tw)


def _runs(held: np.ndarray) -> list[tuple[int, int]]:
    """Maximal stretches of keys [a, b] joined by moving (not held) segments."""
    runs, a = [], None
    for i, h in enumerate(held):
        if not h and a is None:
            a = i
        if h and a is not None:
            runs.append((a, i))
            a = None
    if a is not None:
        runs.append((a, len(held)))
    return runs


def _joint(
    j,
    Qk: np.ndarray,
    kt: np.ndarray,
    kappa: np.ndarray,
    tw: np.ndarray,
    seg: np.ndarray,
    rotation: str | None,
    scalar: str,
) -> np.ndarray:
    """One joint's coordinates ``(N, dof)``.

    Held segments stay still; each moving stretch of keys goes by squad/slerp (``rotation``, ball
    joints) or by the scalar cubic.
    """
    n = len(kappa)
    if len(kt) == 1:
        return np.tile(Qk[0], (n, 1))
    held = np.all(Qk[1:] == Qk[:-1], axis=1)  # segment i keeps the joint still
    still = held[seg]
    quats = np.zeros((n, 4))
    out = np.tile(Qk[0], (n, 1)).astype(float)
    for a, b in _runs(held):
        m = (kappa >= a) & (kappa <= b) & ~still
        if not m.any():
            continue
        if rotation is not None:
            key_quats = (
                rotvec_to_quat(Qk[a : b + 1])
                if j.type == "ball"
                else joint_quat(j.axes, Qk[a : b + 1])
            )
            quats[m] = interpolate_keys(key_quats, kappa[m] - a, rotation, kt[a : b + 1])
        else:
            out[m] = _scalar(kt[a : b + 1], Qk[a : b + 1], tw[m], scalar)
    out[still] = Qk[seg[still]]
    if rotation is None:
        return out
    prev = Qk[0]
    for k in range(n):  # back to angles, each nearest the previous frame's
        if not still[k]:
            out[k] = _back(j, quats[k], prev)
        prev = out[k]
    return out


def _back(j, q: np.ndarray, prev: np.ndarray) -> np.ndarray:
    """Joint ``j``'s coordinates of rotation ``q`` nearest ``prev``."""
    if j.type != "ball":
        return angles_near(j.axes, q, prev)
    R = quat_to_matrix(q)
    v = ball_coordinates(R, near=prev)
    if np.any(v < np.asarray(j.lower)) or np.any(v > np.asarray(j.upper)):
        v = ball_coordinates(R)  # |v| <= π: inside the default box
    return v


def inbetween(
    keys: KeyframeSet,
    times,
    velocity: VelocityCurve,
    rotation: str = "squad",
    scalar: str = "natural",
    skip=(),
) -> Inbetweens:
    """Frames at ``times`` [s] from ``keys``.

    Joints named in ``skip`` are left at the first key (the caller drives them, e.g. a root along
    a path).

    Raises:
        MotionError: an unknown rotation or scalar method.
    """
    if rotation not in ROTATION_METHODS:
        raise MotionError(
            f"inbetween.rotation: unknown method {rotation!r}; valid: {choices(ROTATION_METHODS)}"
        )
    if scalar not in SCALAR_METHODS:
        raise MotionError(
            f"inbetween.scalar: unknown method {scalar!r}; valid: {choices(SCALAR_METHODS)}"
        )
    fig = keys.figure
    t = np.asarray(times, dtype=float)
    kt = keys.times
    kappa = key_parameter(kt, t, velocity)
    if len(kt) > 1:
        i = np.clip(np.floor(kappa).astype(int), 0, len(kt) - 2)
        tw = kt[i] + (kappa - i) * (kt[i + 1] - kt[i])
    else:
        tw = np.full_like(t, kt[0])
    frames = np.tile(keys.poses[0], (len(t), 1))
    methods: dict[str, str] = {}
    notes: list[str] = []
    fallback = []
    seg = np.clip(np.floor(kappa).astype(int), 0, max(len(kt) - 2, 0))
    for j in fig.joints:
        if j.dof == 0 or j.name in skip:
            continue
        sl = fig.dof_slice(j.name)
        Qk = keys.poses[:, sl]
        ball = j.type == "ball" or (j.type == "revolute" and j.dof == 3 and davenport_ok(j.axes))
        frames[:, sl] = _joint(j, Qk, kt, kappa, tw, seg, rotation if ball else None, scalar)
        methods[j.name] = rotation if ball else scalar
        if j.type == "revolute" and j.dof == 3 and not ball:
            fallback.append(j.name)
    if fallback:
        notes.append(
            f"3-axis joints with non-orthogonal axes interpolated per coordinate ({scalar}): "
            + ", ".join(fallback)
        )
    # keys exactly at their times (the skipped joints are the caller's)
    cols = np.ones(fig.dof, bool)
    for name in skip:
        cols[fig.dof_slice(name)] = False
    for k, tk in enumerate(kt):
        hit = np.flatnonzero(t == tk)
        if hit.size:
            frames[np.ix_(hit, np.flatnonzero(cols))] = keys.poses[k][cols]
    return clamp(fig, frames, methods, notes)


def clamp(fig, frames: np.ndarray, methods: dict, notes: list[str]) -> Inbetweens:
    """Clamp ``frames`` to the figure's limits and record where (see :class:`Inbetweens`)."""
    lo, hi = fig.lower, fig.upper
    clipped = np.clip(frames, lo, hi)
    amount = np.abs(clipped - frames)
    hit = amount > 0
    names = tuple(n for n, h in zip(fig.dof_names, hit.any(axis=0), strict=False) if h)
    if names:
        n = int(hit.any(axis=1).sum())
        notes = notes + [
            f"{n} frame(s) clamped to the joint limits (largest {amount.max():.3g} rad or m): "
            + ", ".join(names[:8])
            + (" ..." if len(names) > 8 else "")
        ]
    return Inbetweens(
        clipped, hit.sum(axis=1), amount.max(axis=1, initial=0.0), names, methods, tuple(notes)
    )
