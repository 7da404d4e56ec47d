"""A multi-axis revolute joint's rotation and back: coordinates ↔ quaternion.

A revolute joint with axes a₁, a₂, a₃ turns intrinsically about them in order at one point
(``figure/joint.py``, ``kinematics/fk.py``): R = R(a₁, θ₁) R(a₂, θ₂) R(a₃, θ₃).  Inbetweening
slerps or squads that rotation, then needs θ back for each frame.

Back from a rotation: ``scipy.spatial.transform.Rotation.as_davenport(axes, "intrinsic")``
gives the principal angles for axes with a₁ ⊥ a₂ and a₂ ⊥ a₃ (every 3-axis joint of the
built-in figures, "yxz", "zyx", and every BVH channel order such as "zxy").  The rotation has
a second set of angles, (θ₁ + π, φ − θ₂, θ₃ + π) with R(a₂, φ) = R(a₁, π) R(a₃, π), and each
angle may be shifted by 2π; :func:`angles_near` takes the set nearest the previous frame's
angles, so a clip's angles neither wrap nor flip.  At gimbal lock (a₁ and the turned a₃
parallel within 1e-7 rad, where scipy itself sets θ₃ = 0) only θ₁ ± θ₃ is defined: θ₃ is kept
from the previous frame and θ₁ solved.

Joints whose axes are not orthogonal in that sense are not converted; :func:`davenport_ok`
says which, and the inbetweener interpolates their coordinates one by one instead (reported).
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.spatial.transform import Rotation

from nlpik.spatial import quat_from_axis_angle, quat_multiply, quat_to_matrix

_ORTHO = 1e-9
_LOCK = 1e-7  # [rad] a₁ and the turned a₃ closer than this count as locked (scipy's own threshold)


def joint_quat(axes, angles) -> np.ndarray:
    """Q = q(a₁, θ₁) q(a₂, θ₂) … for angles ``(..., k)`` [rad]; result ``(..., 4)`` (w, x, y, z)."""
    axes = np.asarray(axes, dtype=float)
    angles = np.asarray(angles, dtype=float)
    q = quat_from_axis_angle(axes[0], angles[..., 0])
    for i in range(1, len(axes)):
        q = quat_multiply(q, quat_from_axis_angle(axes[i], angles[..., i]))
    return q


def davenport_ok(axes) -> bool:
    """Whether three axes can be converted back by Davenport angles (a₁ ⊥ a₂, a₂ ⊥ a₃)."""
    a = np.asarray(axes, dtype=float)
    if a.shape != (3, 3):
        return False
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    return abs(a[0] @ a[1]) < _ORTHO and abs(a[1] @ a[2]) < _ORTHO


def _angle_about(q: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Signed angle [rad] of rotation(s) q, taken as a rotation about ``axis``."""
    return 2.0 * np.arctan2(q[..., 1:] @ axis, q[..., 0])


def _to_scipy(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(np.concatenate([q[..., 1:], q[..., :1]], axis=-1))


def principal_angles(axes, q) -> np.ndarray:
    """Scipy's principal Davenport angles ``(..., 3)`` of quaternion(s) q for intrinsic ``axes``."""
    axes = np.asarray(axes, dtype=float)
    axes = axes / np.linalg.norm(axes, axis=1, keepdims=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock: handled in angles_near
        return _to_scipy(np.asarray(q, dtype=float)).as_davenport(axes, "intrinsic")


def angles_near(axes, q, previous) -> np.ndarray:
    """The joint angles ``(3,)`` of unit quaternion ``q`` nearest ``previous`` (3,) [rad].

    Candidates: the principal set and the second set, each angle shifted by a multiple of 2π
    towards ``previous``; the nearer candidate (largest |Δθ| smallest) wins.
    """
    axes = np.asarray(axes, dtype=float)
    axes = axes / np.linalg.norm(axes, axis=1, keepdims=True)
    q = np.asarray(q, dtype=float)
    prev = np.asarray(previous, dtype=float)
    base = principal_angles(axes, q)
    half_turns = quat_multiply(
        quat_from_axis_angle(axes[0], np.pi), quat_from_axis_angle(axes[2], np.pi)
    )
    phi = float(_angle_about(half_turns, axes[1]))
    other = np.array([base[0] + np.pi, phi - base[1], base[2] + np.pi])
    best, best_cost = None, np.inf
    for cand in (base, other):
        cand = _locked(axes, q, cand, prev)
        cand = cand + 2 * np.pi * np.round((prev - cand) / (2 * np.pi))
        cost = float(np.max(np.abs(cand - prev)))
        if cost < best_cost:
            best, best_cost = cand, cost
    return best


def _locked(axes: np.ndarray, q: np.ndarray, theta: np.ndarray, prev: np.ndarray) -> np.ndarray:
    """At gimbal lock keep θ₃ from ``prev`` and solve θ₁ so the rotation still equals q."""
    w3 = quat_to_matrix(joint_quat(axes[:2], theta[:2])) @ axes[2]
    gap = np.arctan2(np.linalg.norm(np.cross(w3, axes[0])), abs(w3 @ axes[0]))
    if gap > _LOCK:
        return theta
    theta = theta.copy()
    theta[2] = prev[2]
    rest = joint_quat(axes[1:], theta[1:])
    first = quat_multiply(q, rest * np.array([1.0, -1.0, -1.0, -1.0]))  # q · rest⁻¹ = q(a₁, θ₁)
    theta[0] = float(_angle_about(first, axes[0]))
    return theta


def track_angles(axes, quats, start) -> np.ndarray:
    """Angles ``(N, 3)`` of quaternions ``(N, 4)``, each set nearest the previous frame's.

    The first is nearest ``start``.
    """
    out = np.empty((len(quats), 3))
    prev = np.asarray(start, dtype=float)
    for i, q in enumerate(np.asarray(quats, dtype=float)):
        prev = angles_near(axes, q, prev)
        out[i] = prev
    return out


def joint_matrix(axes, angles) -> np.ndarray:
    """R = R(a₁, θ₁) R(a₂, θ₂) … as ``(..., 3, 3)`` matrices."""
    return quat_to_matrix(joint_quat(axes, angles))
