"""MJCF geoms: each a collision capsule of its body and, when the body has no ``<inertial>``, a
share of the body's mass.

Following MuJoCo's XML reference: ``type`` (default sphere), ``size`` (sphere: r; capsule and
cylinder: r and the half-length, or ``fromto`` for the axis; box and ellipsoid: half-extents),
``pos`` and the frame orientation, ``mass`` or else ``density`` (default 1000 kg/m³) × volume,
``contype`` and ``conaffinity`` (both 0: a visual geom, which has mass but does not collide).
Capsules follow :mod:`nlpik.figure.shapes` (cylinder → capsule, box → bounding capsule); an
ellipsoid with semi-axes a ≥ b ≥ c becomes the capsule of radius b from −(a − b) to a − b on its
long axis, which holds it.  Meshes, planes, height fields and SDFs give no capsule, and a mesh's
volume is unknown, so a body whose mass comes from a mesh geom without ``mass`` has no declared
mass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nlpik.errors import FigureError, FileFormatError
from nlpik.figure.mjcf_xml import Compiler, number, numbers, orientation, quat_from_z
from nlpik.figure.shapes import Capsule, box_capsule, capsule_on_axis, sphere
from nlpik.spatial.quaternion import quat_to_matrix

GEOM_TYPES = ("sphere", "capsule", "cylinder", "box", "ellipsoid", "plane", "mesh", "hfield", "sdf")
#: How many size numbers a geom needs: without fromto, and with it (its length comes from fromto).
_NEED = {
    "sphere": (1, 1),
    "capsule": (2, 1),
    "cylinder": (2, 1),
    "box": (3, 2),
    "ellipsoid": (3, 2),
}


@dataclass(frozen=True)
class Geom:
    """What one geom gives: a capsule (or None), its mass [kg] (None: unknown) and centre [m] in
    its body's frame, and why it has no capsule (``skipped``: its type, or ``"visual"``)."""

    capsule: Capsule | None
    mass: float | None
    center: np.ndarray
    skipped: str | None = None


def read_geom(attrs: dict, name: str, link, pos0, R0, compiler: Compiler, at: str) -> Geom:
    """The geom of attributes ``attrs`` in a body whose frame is (pos0, R0) in ``link``'s frame."""
    gtype = attrs.get("type", "sphere")
    if gtype not in GEOM_TYPES:
        raise FileFormatError(f"{at}: type={gtype!r}; valid geom types: {', '.join(GEOM_TYPES)}")
    given = numbers(attrs.get("size"), "size", at, (1, 2, 3), np.zeros(3))
    if np.any(given < 0):
        raise FileFormatError(f'{at}: size="{attrs.get("size")}" must be >= 0')
    fromto = "fromto" in attrs and gtype in ("capsule", "cylinder", "box", "ellipsoid")
    if gtype in _NEED and "size" in attrs and len(given) < _NEED[gtype][fromto]:
        raise FileFormatError(
            f'{at}: size="{attrs["size"]}": a {gtype} needs {_NEED[gtype][fromto]} numbers'
        )
    size = np.concatenate([given, np.zeros(3 - len(given))])
    if fromto:
        ft = numbers(attrs["fromto"], "fromto", at, 6)
        a, b = ft[:3], ft[3:]
        pos = (a + b) / 2
        half = np.linalg.norm(b - a) / 2
        if half < 1e-12:
            raise FileFormatError(f"{at}: fromto has two equal ends")
        R = quat_to_matrix(quat_from_z((a - b) / (2 * half)))  # z from b to a, as MuJoCo has it
        size = np.array([size[0], size[1] if gtype in ("box", "ellipsoid") else half, half])
    else:
        pos = numbers(attrs.get("pos"), "pos", at, 3, np.zeros(3))
        R = quat_to_matrix(orientation(attrs, compiler, at))
    center = pos0 + R0 @ pos
    R = R0 @ R
    volume = _volume(gtype, size)
    if "mass" in attrs:
        mass = number(attrs["mass"], "mass", at)
    elif volume is None:
        mass = None
    else:
        mass = number(attrs.get("density", "1000"), "density", at) * volume
    if mass is not None and mass < 0:
        raise FileFormatError(f"{at}: mass must be >= 0 [kg]; got {mass}")
    if attrs.get("contype", "1") == "0" and attrs.get("conaffinity", "1") == "0":
        return Geom(None, mass, center, "visual")
    try:
        capsule = _capsule(gtype, size, name, link, center, R)
    except FigureError as exc:
        raise FileFormatError(f"{at}: {exc}") from None
    return Geom(capsule, mass, center, None if capsule is not None else gtype)


def _capsule(gtype: str, size: np.ndarray, name: str, link, center, R) -> Capsule | None:
    if gtype == "sphere":
        return sphere(name, link, center, size[0])
    if gtype in ("capsule", "cylinder"):
        return capsule_on_axis(name, link, center, R, 2, size[1], size[0])
    if gtype == "box":
        return box_capsule(name, link, center, R, size[:3])
    if gtype == "ellipsoid":
        k = int(np.argmax(size[:3]))
        b = float(np.sort(size[:3])[1])
        return capsule_on_axis(name, link, center, R, k, float(size[k]) - b, b)
    return None


def _volume(gtype: str, size: np.ndarray) -> float | None:
    """MuJoCo's geom volume [m³]; None where it needs a mesh."""
    if gtype == "sphere":
        return 4 / 3 * math.pi * size[0] ** 3
    if gtype == "capsule":
        return math.pi * size[0] ** 2 * (2 * size[1] + 4 / 3 * size[0])
    if gtype == "cylinder":
        return math.pi * size[0] ** 2 * 2 * size[1]
    if gtype == "box":
        return 8 * size[0] * size[1] * size[2]
    if gtype == "ellipsoid":
        return 4 / 3 * math.pi * size[0] * size[1] * size[2]
    if gtype in ("plane", "hfield"):
        return 0.0
    return None
