"""Figures: hierarchical models as immutable trees of joints with named sites."""

from __future__ import annotations

from nlpik.figure.builtin import BUILTIN_FIGURES, builtin_figure, chain, humanoid, octopus, panda
from nlpik.figure.coordinates import ball_coordinates, ball_turn, joint_rotation
from nlpik.figure.figure import Figure
from nlpik.figure.floating import with_floating_base
from nlpik.figure.io import load_figure, sample_path, save_figure
from nlpik.figure.joint import Joint, Site, ball, fixed, prismatic, revolute
from nlpik.figure.mimic import with_free_mimic_joints

__all__ = [
    "BUILTIN_FIGURES",
    "Figure",
    "Joint",
    "Site",
    "ball",
    "ball_coordinates",
    "ball_turn",
    "builtin_figure",
    "chain",
    "fixed",
    "humanoid",
    "joint_rotation",
    "load_figure",
    "octopus",
    "panda",
    "prismatic",
    "revolute",
    "sample_path",
    "save_figure",
    "with_floating_base",
    "with_free_mimic_joints",
]
