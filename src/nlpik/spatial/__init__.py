"""Spatial math: quaternions (w, x, y, z), rotation matrices, rotation vectors, slerp and squad.

Quaternions are scalar first, ``(w, x, y, z)``, the seed's ``(s, x, y, z)``.  Every function
accepts batched numpy arrays of shape ``(..., 4)`` (and ``(..., 3, 3)`` for matrices).
Rotation matrices act on column vectors.
"""

from __future__ import annotations

from nlpik.spatial.axis_angle import axis_angle_matrix, axis_angle_rows
from nlpik.spatial.quaternion import (
    quat_add,
    quat_conjugate,
    quat_from_axis_angle,
    quat_from_matrix,
    quat_from_rpy,
    quat_identity,
    quat_inverse,
    quat_multiply,
    quat_norm,
    quat_normalize,
    quat_rotate,
    quat_to_axis_angle,
    quat_to_matrix,
    quat_to_matrix4,
    rotation_angle_between,
)
from nlpik.spatial.rotation_vector import (
    rotvec_from_matrix,
    rotvec_from_quat,
    rotvec_nearest,
    rotvec_to_matrix,
    rotvec_to_quat,
)
from nlpik.spatial.slerp import slerp
from nlpik.spatial.squad import squad, squad_control_points, squad_tangent_controls
from nlpik.spatial.symbolic import axis_angle_matrix_sym, quat_to_matrix_sym, rotvec_matrix_sym

__all__ = [
    "axis_angle_matrix",
    "axis_angle_rows",
    "axis_angle_matrix_sym",
    "quat_add",
    "quat_conjugate",
    "quat_from_axis_angle",
    "quat_from_matrix",
    "quat_from_rpy",
    "quat_identity",
    "quat_inverse",
    "quat_multiply",
    "quat_norm",
    "quat_normalize",
    "quat_rotate",
    "quat_to_axis_angle",
    "quat_to_matrix",
    "quat_to_matrix4",
    "quat_to_matrix_sym",
    "rotation_angle_between",
    "rotvec_from_matrix",
    "rotvec_from_quat",
    "rotvec_matrix_sym",
    "rotvec_nearest",
    "rotvec_to_matrix",
    "rotvec_to_quat",
    "slerp",
    "squad",
    "squad_control_points",
    "squad_tangent_controls",
]
