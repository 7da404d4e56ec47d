"""A URDF link's body: its ``<inertial>`` mass and its ``<collision>`` geometry as capsules.

* ``<inertial>``: ``<mass value>`` [kg] at ``<origin xyz>`` in the link frame (the inertia tensor
  is not needed for the centre of mass and is not read).  A link moved by a non-fixed joint with
  no ``<inertial>`` is *undeclared* (:class:`~nlpik.figure.mass.LinkMass` with declared=False),
  unless the robot is loaded with ``massless=True``; a link on a fixed joint without one is a
  frame and has no mass entry.
* ``<collision>``: ``<geometry>`` sphere, capsule (a common extension), cylinder and box become
  capsules as :mod:`nlpik.figure.shapes` says, placed by the collision's ``<origin xyz rpy>``;
  meshes are counted and skipped.  Shapes are named after their link, ``link[i]`` when a link has
  several.
"""

from __future__ import annotations

from collections.abc import Callable
from xml.etree.ElementTree import Element

import numpy as np

from nlpik.errors import FigureError, FileFormatError
from nlpik.figure.mass import LinkMass
from nlpik.figure.shapes import Capsule, box_capsule, capsule_on_axis, sphere
from nlpik.spatial.quaternion import quat_from_rpy, quat_to_matrix


def link_bodies(
    robot: Element,
    parent_joint: dict[str, str | None],
    fixed: set[str],
    where: str,
    numbers: Callable,
    massless: bool = False,
) -> tuple[tuple[LinkMass, ...], tuple[Capsule, ...], int]:
    """(masses, capsules, skipped meshes) of every ``<link>`` of ``robot``.

    Args:
        robot: the ``<robot>`` element.
        parent_joint: link → the joint whose frame is the link's (None for the root link).
        fixed: names of the fixed joints.
        where: the file, for messages.
        numbers: ``numbers(el, attr, n, at, default)``, the importer's attribute reader.
        massless: take a moving link without ``<inertial>`` as massless on purpose.
    """
    masses, shapes, skipped = [], [], 0
    for el in robot.findall("link"):
        link = el.get("name")
        joint = parent_joint.get(link)
        at = f"{where}: link {link!r}"
        inertial = el.find("inertial")
        if inertial is not None:
            masses.append(_mass(inertial, link, joint, at, numbers))
        elif joint is not None and joint not in fixed:
            masses.append(LinkMass(link, joint, 0.0, declared=massless))
        collisions = el.findall("collision")
        for i, col in enumerate(collisions):
            name = link if len(collisions) == 1 else f"{link}[{i}]"
            shape = _shape(col, name, joint, f"{at}: <collision> {i + 1}", numbers)
            if shape is None:
                skipped += 1
            else:
                shapes.append(shape)
    return tuple(masses), tuple(shapes), skipped


def _mass(inertial: Element, link: str, joint, at: str, numbers) -> LinkMass:
    mass_el = inertial.find("mass")
    if mass_el is None or mass_el.get("value") is None:
        raise FileFormatError(f'{at}: <inertial> has no <mass value="..."/>; give the mass [kg]')
    (mass,) = numbers(mass_el, "value", 1, f"{at}: <inertial><mass>", None)
    if mass < 0:
        raise FileFormatError(f"{at}: <inertial><mass value> is {mass}; a mass must be >= 0 [kg]")
    xyz = numbers(inertial.find("origin"), "xyz", 3, f"{at}: <inertial><origin>", (0.0, 0.0, 0.0))
    return LinkMass(link, joint, mass, xyz)


def _shape(col: Element, name: str, joint, at: str, numbers) -> Capsule | None:
    origin = col.find("origin")
    xyz = np.array(numbers(origin, "xyz", 3, f"{at}: <origin>", (0.0, 0.0, 0.0)))
    rpy = numbers(origin, "rpy", 3, f"{at}: <origin>", (0.0, 0.0, 0.0))
    R = quat_to_matrix(quat_from_rpy(*rpy))
    geometry = col.find("geometry")
    if geometry is None or len(geometry) == 0:
        raise FileFormatError(f"{at}: no <geometry> inside; give a box, cylinder, sphere or mesh")
    geo = geometry[0]
    where = f"{at}: <{geo.tag}>"
    try:
        if geo.tag == "sphere":
            return sphere(name, joint, xyz, numbers(geo, "radius", 1, where, None)[0])
        if geo.tag in ("cylinder", "capsule"):
            r = numbers(geo, "radius", 1, where, None)[0]
            length = numbers(geo, "length", 1, where, None)[0]
            if length < 0:
                raise FigureError(f"length must be >= 0 [m]; got {length}")
            return capsule_on_axis(name, joint, xyz, R, 2, length / 2, r)
        if geo.tag == "box":
            size = np.array(numbers(geo, "size", 3, where, None))
            return box_capsule(name, joint, xyz, R, size / 2)
    except TypeError:  # numbers() returned the default None: the attribute is missing
        raise FileFormatError(f"{where} lacks a size attribute (radius, length or size)") from None
    except FigureError as exc:
        raise FileFormatError(f"{where}: {exc}") from None
    if geo.tag == "mesh":
        return None
    raise FileFormatError(
        f"{at}: unknown geometry <{geo.tag}>; valid: box, cylinder, sphere, capsule, mesh"
    )
