"""Independent references for the goal tests: central finite differences and closed-form
potentials."""

from __future__ import annotations

import numpy as np


def potential(goal, R: np.ndarray, p: np.ndarray, q: np.ndarray) -> float:
    """The potential P of ``goal`` at a numeric frame, written from the issue's formulas in
    numpy."""
    kind = goal.kind
    if kind == "position":
        return float(np.sum((np.array(goal.target) - p) ** 2))
    if kind in ("orientation", "pose"):
        cx, cy = goal.scale
        P = cx**2 * np.sum((np.array(goal.x_axis) - R[:, 0]) ** 2) + cy**2 * np.sum(
            (np.array(goal.y_axis) - R[:, 1]) ** 2
        )
        if kind == "pose":
            P += np.sum((np.array(goal.target) - p) ** 2)
        return float(P)
    if kind == "aim":
        a = R @ np.array(goal.axis)
        d = np.array(goal.target) - p
        return float(2.0 - 2.0 * a @ d / np.linalg.norm(d))  # |a − d̂|² = 2 − 2 cos(angle)
    if kind == "line":
        d = p - np.array(goal.point)
        u = np.array(goal.direction) / np.linalg.norm(goal.direction)
        return float(np.sum(np.cross(d, u) ** 2))  # squared distance to the line
    if kind == "plane":
        n = np.array(goal.normal) / np.linalg.norm(goal.normal)
        return float((n @ (p - np.array(goal.point))) ** 2)
    if kind == "halfspace":
        n = np.array(goal.normal) / np.linalg.norm(goal.normal)
        return float(max(0.0, n @ (p - np.array(goal.point))) ** 2)
    if kind == "box":
        # squared distance to the box
        return float(np.sum((p - np.clip(p, goal.lower, goal.upper)) ** 2))
    if kind == "posture":
        return float(np.sum(np.array(goal.stiffness) * (q - np.array(goal.reference)) ** 2))
    raise AssertionError(f"no reference potential for {kind}")
