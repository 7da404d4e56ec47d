"""A URDF robot's visual meshes as pyvista meshes, one per ``<visual>``, in its link's frame.

Mesh files are read with trimesh (STL, OBJ, PLY, ... and COLLADA ``.dae`` through pycollada), a
well-kept library for exactly this, each file once per process; boxes, cylinders and spheres are
pyvista's own.  A mesh that is missing or cannot be read gives one warning naming the file and
the link, and that link is drawn as a stick instead (:class:`~nlpik.viz.scene.FigureScene`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from nlpik.figure.urdf_visuals import Visual, urdf_visuals
from nlpik.spatial import quat_to_matrix
from nlpik.viz.backend import pyvista

MESH_COLOR = (0.72, 0.74, 0.78)


@dataclass
class LinkMesh:
    """A visual ready to draw: its mesh in the frame of ``joint`` (None: the world), colour."""

    link: str
    joint: str | None
    mesh: object
    color: tuple[float, float, float]


@lru_cache(maxsize=256)
def _read(path: str):
    """(vertices (n, 3), faces (m, 3)) of a mesh file, through trimesh; a scene is merged."""
    import trimesh

    loaded = trimesh.load(path, force="mesh", process=False)
    return np.asarray(loaded.vertices, dtype=float), np.asarray(loaded.faces, dtype=np.int64)


def _shape(v: Visual):
    pv = pyvista()
    if v.kind == "box":
        x, y, z = v.size
        return pv.Box(bounds=(-x / 2, x / 2, -y / 2, y / 2, -z / 2, z / 2))
    if v.kind == "cylinder":
        r, length = v.size
        return pv.Cylinder(radius=r, height=length, direction=(0, 0, 1), resolution=24)
    if v.kind == "sphere":
        return pv.Sphere(radius=v.size[0])
    if v.file is None:
        raise FileNotFoundError(f"mesh {v.uri!r} not found")
    verts, faces = _read(str(v.file))
    verts = verts * np.asarray(v.scale)
    cells = np.hstack([np.full((len(faces), 1), 3), faces]).ravel()
    return pv.PolyData(verts, cells)


def link_meshes(figure) -> list[LinkMesh]:
    """Every visual of ``figure`` (a URDF figure; ``[]`` otherwise) that could be read, placed in
    its link frame; a warning for each one that could not."""
    out = []
    for v in urdf_visuals(figure):
        try:
            mesh = _shape(v)
        except Exception as exc:  # noqa: BLE001 - any unreadable mesh: that link as a stick
            warnings.warn(
                f"{v.uri or v.kind} of link {v.link!r}: not drawn ({exc}); the link is a stick",
                stacklevel=2,
            )
            continue
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = quat_to_matrix(v.quat), v.xyz
        mesh = mesh.transform(T, inplace=False)
        rgb = tuple(v.rgba[:3]) if v.rgba is not None else MESH_COLOR
        out.append(LinkMesh(v.link, v.joint, mesh, rgb))
    return out
