"""A floating base: a free root (3 translations, then a ball joint) under a figure.

Whole-body IK — feet planted, pelvis free — needs the figure's root to move.
:func:`with_floating_base` puts two joints between the world and the figure: a prismatic joint
``<name>_xyz`` sliding along the world's x, y and z, and a ball joint ``<name>_rot`` whose three
coordinates are a rotation vector (no gimbal lock; see :mod:`nlpik.figure.joint`).  Every joint,
site, link mass and collision shape that hung from the world hangs from ``<name>_rot`` instead,
so the whole figure moves rigidly with the base and turns about the world origin of the fixed
figure (for a URDF robot: its root link's origin).  θ gains six coordinates at its front:
``<name>_xyz[0..2]`` [m], then ``<name>_rot[0..2]`` [rad].
"""

from __future__ import annotations

import dataclasses
import math

from nlpik.errors import FigureError
from nlpik.figure.figure import Figure
from nlpik.figure.joint import Joint, ball, prismatic


def floating_joint_names(name: str = "root") -> tuple[str, str]:
    """(translation joint, rotation joint) of a floating base called ``name``."""
    return f"{name}_xyz", f"{name}_rot"


def with_floating_base(
    figure: Figure, name: str = "root", translation_limit: float = math.inf, xyz=(0.0, 0.0, 0.0)
) -> Figure:
    """``figure`` on a free root: 3 translations [m] along the world axes and a ball joint.

    Args:
        figure: a figure; it must not already float (``meta["floating_base"]``).
        name: prefix of the two new joints (``root`` → ``root_xyz``, ``root_rot``).
        translation_limit: ±limit [m] of each translation (inf: none).
        xyz: where the base's rotation centre sits at rest [m] (the translation joint's origin);
            the world-attached joints' own offsets are kept beneath it.

    Returns:
        A new figure named ``<figure.name>-floating`` with ``meta["floating_base"] = True``.
    """
    if figure.meta.get("floating_base"):
        raise FigureError(f"figure {figure.name!r} already has a floating base")
    if not translation_limit > 0:
        raise FigureError(
            f"floating base: translation_limit must be > 0 [m]; got {translation_limit!r}"
        )
    t_name, r_name = floating_joint_names(name)
    for new in (t_name, r_name):
        if new in figure.joint_index:
            raise FigureError(
                f"figure {figure.name!r} already has a joint {new!r}; give the "
                "floating base another name (with_floating_base(..., name=...))"
            )
    base = [
        prismatic(t_name, None, "xyz", xyz=xyz, lower=-translation_limit, upper=translation_limit),
        ball(r_name, t_name),
    ]
    joints: list[Joint] = [
        dataclasses.replace(j, parent=r_name) if j.parent is None else j for j in figure.joints
    ]
    sites = [dataclasses.replace(s, parent=r_name) if s.parent is None else s for s in figure.sites]
    masses = [
        dataclasses.replace(m, parent=r_name) if m.parent is None else m for m in figure.masses
    ]
    shapes = [
        dataclasses.replace(c, parent=r_name) if c.parent is None else c for c in figure.shapes
    ]
    meta = {**figure.meta, "floating_base": True}
    return Figure(
        f"{figure.name}-floating",
        tuple(base + joints),
        tuple(sites),
        meta=meta,
        masses=tuple(masses),
        shapes=tuple(shapes),
    )
