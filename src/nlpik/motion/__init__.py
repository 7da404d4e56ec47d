"""Kinematic motion control: keyframes along motion paths, and IK-driven motion.

Keyframe inbetweening along motion paths with velocity curves, and IK-driven motion (see
docs/motion.md).

For a frame at time t (the seed's four steps): the velocity curve gives the distance s travelled,
the arc-length table of the motion path Q(u) gives u for s, Q(u) is the position, and the frame is
rendered.  Keyframed figures are inbetweened joint by joint (ball joints through slerp/squad of
their rotation); IK-driven clips re-target one built problem per frame, warm-started.
"""

from __future__ import annotations

from nlpik.errors import MotionError
from nlpik.motion.animate import animate, clip_from_bvh
from nlpik.motion.arclength import ArcLengthTable, arc_length_table
from nlpik.motion.bvh_export import bvh_text, write_bvh
from nlpik.motion.clip import Clip, read_frames
from nlpik.motion.config import MotionConfig, load_motion_config
from nlpik.motion.frames import path_frames
from nlpik.motion.ik_motion import GoalTrack, goals_per_frame, solve_motion
from nlpik.motion.inbetween import Inbetweens, inbetween
from nlpik.motion.joint_rotation import angles_near, joint_quat, track_angles
from nlpik.motion.keyframes import Keyframe, KeyframeSet, resolve_keyframes
from nlpik.motion.orientation import euler_lerp, interpolate_keys, key_parameter, matrix_lerp
from nlpik.motion.paths import MotionPath, motion_path
from nlpik.motion.trajectory import PathMotion, frame_times, path_motion
from nlpik.motion.velocity import VelocityCurve, velocity_curve
from nlpik.motion.video import write_clip_sheet, write_clip_video

__all__ = [
    "ArcLengthTable",
    "Clip",
    "GoalTrack",
    "Inbetweens",
    "Keyframe",
    "KeyframeSet",
    "MotionConfig",
    "MotionError",
    "MotionPath",
    "PathMotion",
    "VelocityCurve",
    "angles_near",
    "animate",
    "arc_length_table",
    "bvh_text",
    "clip_from_bvh",
    "euler_lerp",
    "frame_times",
    "goals_per_frame",
    "inbetween",
    "interpolate_keys",
    "joint_quat",
    "key_parameter",
    "load_motion_config",
    "matrix_lerp",
    "motion_path",
    "path_frames",
    "path_motion",
    "read_frames",
    "resolve_keyframes",
    "solve_motion",
    "track_angles",
    "velocity_curve",
    "write_bvh",
    "write_clip_sheet",
    "write_clip_video",
]
