"""A joint's coordinates ↔ the rotation they make, numeric (for motion, import and export).

* :func:`joint_rotation` — the rotation R (3×3, in the joint frame, after ``origin_quat``) that a
  joint's coordinates make: the product of its axis rotations (revolute), exp([v]×) (ball), the
  identity (prismatic, fixed).  The FK applies exactly this between T_parent_joint and the link.
* :func:`ball_coordinates` — the ball joint coordinates (rotation vector, |v| ≤ π, or the one
  nearest a previous value for continuity) of a rotation matrix: the inverse of the above.  Use
  it to turn slerped or squad-interpolated joint rotations back into θ, or to write a ball
  joint's motion out (convert R to the Euler channels a BVH file wants).
* :func:`ball_turn` — the coordinates after turning a ball joint by φ about one of its joint
  frame's axes (what the geometric baselines CCD and FABRIK do, one axis at a time).

Shapes: coordinates ``(..., k)`` for a k-coordinate joint; matrices ``(..., 3, 3)``.
"""

from __future__ import annotations

import numpy as np

from nlpik.errors import FigureError
from nlpik.figure.joint import Joint
from nlpik.spatial.axis_angle import axis_angle_matrix
from nlpik.spatial.quaternion import quat_from_axis_angle, quat_multiply
from nlpik.spatial.rotation_vector import (
    rotvec_from_matrix,
    rotvec_from_quat,
    rotvec_nearest,
    rotvec_to_matrix,
    rotvec_to_quat,
)


def joint_rotation(joint: Joint, coords) -> np.ndarray:
    """The rotation (3, 3) that a joint's ``coords`` (its :attr:`~Joint.dof` values) make."""
    c = np.asarray(coords, dtype=float).reshape(-1)
    if c.shape != (joint.dof,):
        raise FigureError(f"joint {joint.name!r} has {joint.dof} coordinate(s); got {c.size}")
    if joint.type == "ball":
        return rotvec_to_matrix(c)
    R = np.eye(3)
    if joint.type == "revolute":
        for axis, angle in zip(joint.axes, c, strict=True):
            R = R @ axis_angle_matrix(axis, float(angle))
    return R


def ball_coordinates(R, near=None) -> np.ndarray:
    """A ball joint's coordinates v (..., 3) with exp([v]×) = R (..., 3, 3).

    Without ``near``: the rotation vector with |v| ≤ π (inside the default ±π limits).  With
    ``near`` (..., 3), e.g. the previous frame's coordinates: the equivalent vector nearest it,
    so a motion's coordinates stay continuous through |v| = π (it may then leave the ±π box).
    """
    v = rotvec_from_matrix(R)
    return v if near is None else rotvec_nearest(v, near)


def ball_turn(v, axis: int, angle: float) -> np.ndarray:
    """Ball joint coordinates (3,) ``v`` turned by ``angle`` [rad] about one joint-frame axis.

    ``axis`` (0, 1, 2: x, y, z) is an axis of the joint frame before its motion: exp([v']×) =
    Rot(e_axis, angle) exp([v]×), with |v'| ≤ π.  The joint's world axes are fixed to its parent,
    so turning about one of them leaves the other two where they were.
    """
    e = np.zeros(3)
    e[axis] = 1.0
    q = quat_multiply(quat_from_axis_angle(e, angle), rotvec_to_quat(np.asarray(v, dtype=float)))
    return rotvec_from_quat(q)
