"""The root of a figure along a motion path.

The path drives the figure's root translation: a prismatic joint with three independent axes
attached to the world (a BVH figure's ``Hips_position``, the floating humanoid's ``root_xyz``).
Its link origin is p = o + R₀ A θ (o, R₀ the joint's origin, A its axes as columns), so the
coordinates for a path point p are θ = (R₀ A)⁻¹ (p − o).

With ``follow`` the root also turns with the path: the revolute 3-DoF joint (or the ball joint,
as on the floating humanoid) right below the root translation gets the rotation F(t) F(0)ᵀ composed
with its keyed rotation, F the path's rotation-minimising frame (:mod:`nlpik.motion.frames`), so the
body keeps its keyed heading relative to the path's direction and does not roll.
"""

from __future__ import annotations

import numpy as np

from nlpik.errors import MotionError
from nlpik.figure.coordinates import ball_coordinates
from nlpik.figure.figure import Figure
from nlpik.figure.joint import Joint
from nlpik.motion.frames import path_frames
from nlpik.motion.joint_rotation import davenport_ok, joint_quat, track_angles
from nlpik.motion.trajectory import PathMotion
from nlpik.spatial import quat_from_matrix, quat_multiply, quat_to_matrix, rotvec_to_quat

TAKES_ROOT_PATH = (
    "BVH figures (e.g. Hips_position)",
    'humanoid with params root = "floating" (root_xyz)',
    "any figure whose root joint is prismatic with 3 axes",
)


def _is_translation_root(j: Joint) -> bool:
    return (
        j.parent is None
        and j.type == "prismatic"
        and j.dof == 3
        and abs(np.linalg.det(np.asarray(j.axes))) > 1e-9
    )


def root_translation_joint(figure: Figure, name: str | None = None, what: str = "root") -> Joint:
    """The joint a root path drives: ``name``, or the figure's only prismatic 3-axis root joint.

    Raises:
        MotionError: (one line) the figure has none, several, or ``name`` is not one; says which
            figures take a root path.
    """
    roots = [j for j in figure.joints if _is_translation_root(j)]
    if name is not None:
        j = figure.joint(name) if name in figure.joint_index else None
        if j is None or not _is_translation_root(j):
            raise MotionError(
                f"{what}.joint: {name!r} is not a root translation joint of {figure.name!r} "
                f"(a prismatic joint with 3 independent axes attached to the world); "
                f"candidates: {[r.name for r in roots] or 'none'}"
            )
        return j
    if not roots:
        raise MotionError(
            f"{what}.path: figure {figure.name!r} has no root translation coordinates, so it "
            f"cannot follow a root path; figures that can: {'; '.join(TAKES_ROOT_PATH)}"
        )
    if len(roots) > 1:
        raise MotionError(
            f"{what}: figure {figure.name!r} has several root translation joints "
            f'{[r.name for r in roots]}; name one with joint = "..."'
        )
    return roots[0]


def root_origin(joint: Joint) -> tuple[np.ndarray, np.ndarray]:
    """(o (3,), M = R₀ A (3, 3)) of a root translation joint: its origin is o + M θ."""
    R0 = quat_to_matrix(np.asarray(joint.origin_quat))
    return np.asarray(joint.origin_xyz), R0 @ np.asarray(joint.axes).T


def root_coordinates(joint: Joint, positions) -> np.ndarray:
    """Coordinates ``(N, 3)`` of the root translation joint that put its origin at ``positions``."""
    o, M = root_origin(joint)
    return np.linalg.solve(M, (np.asarray(positions, dtype=float) - o).T).T


def root_position(joint: Joint, coords) -> np.ndarray:
    """World position(s) of the root joint's origin for coordinates ``(..., 3)``."""
    o, M = root_origin(joint)
    return o + np.asarray(coords, dtype=float) @ M.T


def rotation_joint_below(figure: Figure, root: Joint, what: str = "root") -> Joint:
    """The revolute 3-DoF or ball joint right below ``root`` that ``follow`` turns.

    Raises:
        MotionError: there is none, or its axes cannot be converted back (not a₁ ⊥ a₂ ⊥ a₃).
    """
    kids = [figure.joint(n) for n in figure.children.get(root.name, ())]
    rot = [j for j in kids if j.type == "ball" or (j.type == "revolute" and j.dof == 3)]
    if not rot:
        raise MotionError(
            f"{what}.follow: {root.name!r} has no revolute 3-DoF child joint to turn with the "
            f"path; set follow = false"
        )
    if rot[0].type == "revolute" and not davenport_ok(rot[0].axes):
        raise MotionError(
            f"{what}.follow: joint {rot[0].name!r} has non-orthogonal axes; its angles cannot be "
            "recovered from a rotation; set follow = false"
        )
    return rot[0]


def follow_angles(
    figure: Figure, root: Joint, joint: Joint, motion: PathMotion, times, keyed: np.ndarray
) -> np.ndarray:
    """Angles ``(N, 3)`` of ``joint`` turning with the path's RMF relative to t = 0.

    The turn is composed with the joint's keyed angles ``keyed`` (N, 3).
    """
    u = motion.parameter(np.asarray(times, dtype=float))
    F = path_frames(motion.path, np.maximum.accumulate(u))
    turn = quat_from_matrix(F @ F[0].T)  # world turn since the start
    # parent frame of the joint
    C = quat_multiply(np.asarray(root.origin_quat), np.asarray(joint.origin_quat))
    Cinv = C * np.array([1.0, -1.0, -1.0, -1.0])
    local = quat_multiply(quat_multiply(Cinv, turn), C)
    if joint.type == "ball":
        q = quat_multiply(local, rotvec_to_quat(keyed))
        out, prev = np.empty((len(q), 3)), keyed[0]
        for i, qi in enumerate(q):  # each nearest the previous frame's vector
            prev = out[i] = ball_coordinates(quat_to_matrix(qi), near=prev)
        return out
    q = quat_multiply(local, joint_quat(joint.axes, keyed))
    return track_angles(joint.axes, q, keyed[0])
