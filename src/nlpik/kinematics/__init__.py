"""Forward kinematics, written once as a CasADi expression graph (numeric and symbolic)."""

from __future__ import annotations

from nlpik.kinematics.axes import JointAxes
from nlpik.kinematics.fk import Kinematics, forward_frames, kinematics

__all__ = ["JointAxes", "Kinematics", "forward_frames", "kinematics"]
