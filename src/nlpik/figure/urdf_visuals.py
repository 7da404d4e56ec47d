"""A URDF robot's ``<visual>`` geometry, for pictures: meshes (STL, OBJ, DAE, ... by file) and
boxes, cylinders and spheres, each placed in the frame of the nlpik joint that moves its link.

Mesh files are named by ``package://PKG/path`` (looked for in the URDF file's ancestors: a
folder named PKG, or one holding PKG; then in ``ROS_PACKAGE_PATH``), ``file://path`` or a path
relative to the URDF file.  Nothing here reads the meshes (:mod:`nlpik.viz.meshes` does); a file
that cannot be found keeps ``file = None`` and the renderer draws that link as a stick.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nlpik.figure.figure import Figure
from nlpik.spatial import quat_from_rpy


@dataclass(frozen=True)
class Visual:
    """One ``<visual>`` of a link.

    Attributes:
        link: the URDF link.
        joint: the nlpik joint whose frame the link is (None: the world).
        kind: ``mesh``, ``box``, ``cylinder`` or ``sphere``.
        uri: a mesh's filename as written; file: where it was found (None: not found).
        scale: a mesh's scale per axis; size: box sides, (radius, length) or (radius,) [m].
        xyz, quat: the visual's origin in the link frame [m], (w, x, y, z).
        rgba: its material colour, if the URDF gives one.
    """

    link: str
    joint: str | None
    kind: str
    uri: str = ""
    file: Path | None = None
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    size: tuple[float, ...] = ()
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    rgba: tuple[float, float, float, float] | None = None


def _floats(text: str | None, n: int, default) -> tuple[float, ...]:
    if not text:
        return tuple(default)
    try:
        v = tuple(float(x) for x in text.split())
    except ValueError:
        return tuple(default)
    return v if len(v) == n else tuple(default)


def resolve_mesh(uri: str, urdf: Path) -> Path | None:
    """The file a mesh ``uri`` of the URDF file ``urdf`` names, or None if it is not there."""
    if uri.startswith("package://"):
        pkg, _, rest = uri[len("package://") :].partition("/")
        roots = [*urdf.resolve().parents]
        roots += [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
        for root in roots:
            for cand in (root / rest if root.name == pkg else None, root / pkg / rest):
                if cand is not None and cand.is_file():
                    return cand
        return None
    path = Path(uri[len("file://") :] if uri.startswith("file://") else uri)
    path = path if path.is_absolute() else urdf.parent / path
    return path if path.is_file() else None


def urdf_visuals(figure: Figure) -> list[Visual]:
    """The visuals of a figure loaded from a URDF file (``[]`` for any other figure)."""
    meta = figure.meta or {}
    source = meta.get("source")
    if meta.get("format") != "urdf" or not source or not Path(source).is_file():
        return []
    from defusedxml import ElementTree

    urdf = Path(source)
    robot = ElementTree.parse(urdf).getroot()
    child_of = {}
    for j in robot.findall("joint"):
        c = j.find("child")
        if c is not None and j.get("name") in figure.joint_index:
            child_of[c.get("link")] = j.get("name")
    root = meta.get("root_link")
    base = "root_rot" if meta.get("floating_base") and "root_rot" in figure.joint_index else None
    materials = {
        m.get("name"): _floats(m.find("color").get("rgba"), 4, (0.7, 0.7, 0.7, 1.0))
        for m in robot.findall("material")
        if m.find("color") is not None
    }
    out = []
    for link in robot.findall("link"):
        name = link.get("name")
        joint = child_of.get(name, base if name == root else None)
        if name != root and joint is None:
            continue
        for vis in link.findall("visual"):
            geo = vis.find("geometry")
            if geo is None or len(geo) == 0:
                continue
            shape = geo[0]
            origin = vis.find("origin")
            xyz = _floats(origin.get("xyz") if origin is not None else None, 3, (0, 0, 0))
            rpy = _floats(origin.get("rpy") if origin is not None else None, 3, (0, 0, 0))
            quat = tuple(float(v) for v in np.asarray(quat_from_rpy(*rpy)).reshape(4))
            mat = vis.find("material")
            rgba = None
            if mat is not None:
                color = mat.find("color")
                rgba = (
                    _floats(color.get("rgba"), 4, (0.7, 0.7, 0.7, 1.0))
                    if color is not None
                    else materials.get(mat.get("name"))
                )
            common = {"link": name, "joint": joint, "xyz": xyz, "quat": quat, "rgba": rgba}
            if shape.tag == "mesh":
                uri = shape.get("filename") or ""
                scale = _floats(shape.get("scale"), 3, (1, 1, 1))
                out.append(
                    Visual(
                        kind="mesh", uri=uri, file=resolve_mesh(uri, urdf), scale=scale, **common
                    )
                )
            elif shape.tag == "box":
                out.append(
                    Visual(kind="box", size=_floats(shape.get("size"), 3, (0, 0, 0)), **common)
                )
            elif shape.tag == "cylinder":
                size = (float(shape.get("radius", 0)), float(shape.get("length", 0)))
                out.append(Visual(kind="cylinder", size=size, **common))
            elif shape.tag == "sphere":
                out.append(Visual(kind="sphere", size=(float(shape.get("radius", 0)),), **common))
    return out
