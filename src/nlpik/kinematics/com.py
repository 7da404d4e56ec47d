"""The centre of mass, from the one FK: c(θ) = Σᵢ mᵢ (pᵢ(θ) + Rᵢ(θ) cᵢ) / M.

(Rᵢ, pᵢ) is the world frame of the joint link i hangs from (:func:`~nlpik.kinematics.fk.
forward_frames`), cᵢ its centre of mass in that frame and M = Σᵢ mᵢ the figure's total mass
(:mod:`nlpik.figure.mass`).  The expression is built from the same frames as every goal, so
its gradient and Hessian come from CasADi AD; :meth:`Kinematics.com
<nlpik.kinematics.fk.Kinematics.com>` evaluates it numerically, batched as the FK is.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from nlpik.errors import FigureError
from nlpik.figure.figure import Figure


def check_mass_model(figure: Figure) -> float:
    """The figure's total mass [kg], or an error saying that it has none."""
    total = figure.total_mass
    if not total > 0:
        raise FigureError(
            f"figure {figure.name!r} has no mass model (total mass 0): its centre of mass is "
            "undefined; load a URDF with <inertial> elements, an MJCF model, or a built-in "
            "humanoid (de Leva's segment masses)"
        )
    return total


def com_expression(figure: Figure, links: dict):
    """The centre of mass (3×1) over the symbolic link frames ``links[joint] = (R, p)``."""
    total = check_mass_model(figure)
    acc = ca.DM.zeros(3, 1)
    world = ca.DM.zeros(3, 1)
    for m in figure.masses:
        if m.mass == 0.0:
            continue
        c = ca.DM(np.asarray(m.com).reshape(3, 1))
        if m.parent is None:
            world = world + m.mass * c
        else:
            R, p = links[m.parent]
            acc = acc + m.mass * (p + ca.mtimes(R, c))
    return (acc + world) / total


def com_function(figure: Figure, q, links: dict) -> ca.Function:
    """``Function('com', [q], [c])``: the centre of mass [m] at joint vector q."""
    return ca.Function("com", [q], [ca.densify(com_expression(figure, links))], ["q"], ["c"])
