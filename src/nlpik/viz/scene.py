"""A posed figure as pyvista meshes: a URDF robot's visual meshes, links without one as tubes,
joints as spheres, sites as axis triads.

The scene is a view of a joint vector: :meth:`FigureScene.update` recomputes forward kinematics
and overwrites the points (and colours) of a fixed set of meshes in place, so redrawing a new
pose costs one FK evaluation and a few numpy operations, not new actors.

* Links: one tube (an open cylinder) from each joint's parent origin to its own origin.
* Joints: a sphere at each joint origin, coloured by how near the joint is to its limits —
  light grey in the middle of its range, orange from 60 % of the half-range out, red at a limit
  (the largest over a multi-axis joint's axes; unlimited axes count as free); a picture keys
  these colours with :data:`JOINT_KEY`.
* Sites: three short lines along the site's x (red), y (green) and z (blue) axes (the sites
  asked for: a :class:`~nlpik.viz.image.Renderer` draws its goals' sites unless told otherwise).
* Ground: a square grid just below the lowest point, perpendicular to the figure's up axis.
"""

from __future__ import annotations

import numpy as np

from nlpik.figure.figure import Figure
from nlpik.kinematics.fk import kinematics
from nlpik.viz.backend import pyvista
from nlpik.viz.camera import basis, ground_level
from nlpik.viz.meshes import link_meshes

LINK_COLOR = (0.36, 0.47, 0.66)
GROUND_COLOR = (0.80, 0.80, 0.80)
#: Site triad line colours (x, y, z).
AXIS_COLORS = np.array([(0.85, 0.15, 0.15), (0.15, 0.60, 0.15), (0.15, 0.30, 0.90)])
#: Limit nearness t in [0, 1] -> joint colour (piecewise linear between these knots).
_NEAR_T = np.array([0.0, 0.6, 0.9, 1.0])
_NEAR_RGB = np.array(
    [(0.82, 0.82, 0.82), (0.82, 0.82, 0.82), (1.0, 0.62, 0.10), (0.85, 0.05, 0.05)]
)
#: The key to the joint colours a picture shows beside its legend: (line, text colour), the
#: colours those of :data:`_NEAR_RGB` (the grey darkened to be read on white).
JOINT_KEY = (
    ("joints, by range used:", (0.25, 0.25, 0.25)),
    ("grey: mid-range (< 60 %)", (0.45, 0.45, 0.45)),
    ("orange: near a limit (90 %)", tuple(_NEAR_RGB[2] * (0.9, 0.8, 1.0))),
    ("red: at a limit", tuple(_NEAR_RGB[3])),
)


def limit_nearness(figure: Figure, q: np.ndarray) -> np.ndarray:
    """Per joint: 0 at the middle of its range, 1 at a limit (max over its axes), shape (J,)."""
    lo, hi = figure.lower, figure.upper
    finite = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
    lo, hi = np.where(finite, lo, -1.0), np.where(finite, hi, 1.0)  # no inf - inf below
    half, mid = (hi - lo) / 2, (hi + lo) / 2
    t = np.where(finite, np.clip(np.abs(q - mid) / half, 0.0, 1.0), 0.0)
    out = np.zeros(len(figure.joints))
    k = 0
    for i, j in enumerate(figure.joints):
        if j.dof:
            out[i] = t[k : k + j.dof].max()
        k += j.dof
    return out


def nearness_colors(t: np.ndarray) -> np.ndarray:
    """RGB in [0, 1] for limit nearness values ``t``, shape (..., 3)."""
    t = np.asarray(t, dtype=float)
    return np.stack([np.interp(t, _NEAR_T, _NEAR_RGB[:, c]) for c in range(3)], axis=-1)


def figure_points(figure: Figure, qs) -> np.ndarray:
    """Every link origin and site position over the joint vectors ``qs``: what a camera frames.

    ``qs`` is (dof,) or (N, dof); returns shape (M, 3) [m].
    """
    kin = kinematics(figure)
    qs = np.atleast_2d(np.asarray(qs, dtype=float))
    out = []
    for q in qs:
        out.append(kin.links(q)[0])
        if figure.sites:
            out.append(kin.sites(q)[0])
    return np.concatenate(out)


def perpendicular_pair(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors e1, e2 with (e1, e2, d) orthonormal, for unit rows d of shape (n, 3).

    Duff et al., "Building an orthonormal basis, revisited", JCGT 2017.
    """
    s = np.where(d[:, 2] >= 0, 1.0, -1.0)
    a = -1.0 / (s + d[:, 2])
    b = d[:, 0] * d[:, 1] * a
    e1 = np.stack([1.0 + s * d[:, 0] ** 2 * a, s * b, -s * d[:, 0]], axis=1)
    e2 = np.stack([b, s + d[:, 1] ** 2 * a, -d[:, 1]], axis=1)
    return e1, e2


class _Instanced:
    """One PolyData holding n copies of a template whose points are recomputed per update."""

    def __init__(self, template_points: np.ndarray, template_faces: np.ndarray, n: int):
        pv = pyvista()
        self.t = np.asarray(template_points, dtype=float)
        m = len(self.t)
        faces = np.asarray(template_faces).reshape(-1)
        # faces are [k, i0, ..., ik-1, k, ...]: offset the vertex indices of each copy
        offs = np.zeros_like(faces)
        i = 0
        while i < len(faces):
            k = faces[i]
            offs[i + 1 : i + 1 + k] = 1
            i += k + 1
        all_faces = (
            np.concatenate([faces + offs * (c * m) for c in range(n)]) if n else np.zeros(0, int)
        )
        self.mesh = pv.PolyData(
            np.zeros((max(n, 1) * m, 3)) if n else np.zeros((m, 3)), faces=all_faces if n else None
        )
        self.n, self.m = n, m
        self.mesh.point_data["rgb"] = np.zeros((self.mesh.n_points, 3), dtype=np.uint8)

    def set(self, points: np.ndarray, rgb: np.ndarray | None = None, normals=None) -> None:
        """New points (n·m, 3), optionally one colour per copy (n, 3) in [0, 1] and point normals.

        Normals are given, not computed by a filter: smooth shading then costs no pipeline
        update per frame.
        """
        self.mesh.points = np.ascontiguousarray(points.reshape(-1, 3))
        if normals is not None:
            self.mesh.point_data.set_array(np.ascontiguousarray(normals.reshape(-1, 3)), "Normals")
            self.mesh.point_data.active_normals_name = "Normals"
        if rgb is not None:
            self.mesh.point_data["rgb"] = np.repeat(
                (np.asarray(rgb) * 255).astype(np.uint8), self.m, axis=0
            )


class FigureScene:
    """The meshes of ``figure`` in ``plotter``, posed by :meth:`update`.

    Args:
        figure: the figure to draw.
        plotter: a ``pyvista.Plotter`` (off screen or on a display).
        up: the up axis (see :func:`nlpik.viz.camera.up_axis`).
        extent_points: points (n, 3) [m] the ground grid and sizes are scaled to (the poses a
            video or comparison will show); the rest pose's when omitted.
        ground: draw the ground grid.
        triads: the sites drawn with axis triads (default: every site).
        meshes: draw a URDF robot's visual meshes (:mod:`nlpik.viz.meshes`), sticks only where
            a link has none.
    """

    def __init__(
        self,
        figure: Figure,
        plotter,
        up: str,
        extent_points: np.ndarray | None = None,
        ground: bool = True,
        triads=None,
        meshes: bool = True,
    ) -> None:
        pv = pyvista()
        self.figure, self.plotter, self.up = figure, plotter, up
        self.kin = kinematics(figure)
        pts = (
            figure_points(figure, figure.rest)
            if extent_points is None
            else np.asarray(extent_points)
        )
        self.size = max(float(np.ptp(pts, axis=0).max()), 0.1)
        self.link_radius = 0.010 * self.size
        self.joint_radius = 0.018 * self.size
        self.site_length = 0.06 * self.size
        self.parents = np.array(
            [figure.joint_index[j.parent] if j.parent is not None else -1 for j in figure.joints]
        )
        self.meshes = link_meshes(figure) if meshes else []
        self.mesh_actors = []
        for i, m in enumerate(self.meshes):
            actor = plotter.add_mesh(m.mesh, color=m.color, specular=0.2, name=f"mesh-{i}")
            k = -1 if m.joint is None else figure.joint_index[m.joint]
            self.mesh_actors.append((k, actor))
        drawn = {m.joint for m in self.meshes}  # links with a mesh: no stick through them
        self.link_ids = np.array(
            [
                i
                for i in np.flatnonzero(self.parents >= 0)
                if figure.joints[self.parents[i]].name not in drawn
            ],
            dtype=int,
        )
        # a leaf link's end: from its joint to each site set off from it (a chain's tip, a hand,
        # a BVH End Site), or the figure would look a link short
        leaves = set(range(len(figure.joints))) - set(self.parents[self.parents >= 0].tolist())
        self.stub_ids = np.array(
            [
                i
                for i, site in enumerate(figure.sites)
                if site.parent is not None
                and figure.joint_index[site.parent] in leaves
                and site.parent not in drawn
                and np.linalg.norm(site.xyz) > 1e-9
            ],
            dtype=int,
        )
        self.stub_joints = np.array(
            [figure.joint_index[figure.sites[i].parent] for i in self.stub_ids], dtype=int
        )
        tube = _tube_template(12)
        self.links = _Instanced(tube[0], tube[1], len(self.link_ids) + len(self.stub_ids))
        sphere = pv.Sphere(radius=1.0, theta_resolution=14, phi_resolution=10)
        self.joints = _Instanced(
            np.asarray(sphere.points), np.asarray(sphere.faces), len(figure.joints)
        )
        if len(self.link_ids) + len(self.stub_ids):
            plotter.add_mesh(self.links.mesh, color=LINK_COLOR, name="links", specular=0.3)
        plotter.add_mesh(self.joints.mesh, scalars="rgb", rgb=True, name="joints")
        self.sites_mesh = None
        names = [s.name for s in figure.sites] if triads is None else list(triads)
        self.triad_ids = np.array([figure.site_index[n] for n in names], dtype=int)
        if len(self.triad_ids):
            n = len(self.triad_ids)
            lines = np.concatenate([[2, 2 * i, 2 * i + 1] for i in range(3 * n)])
            self.sites_mesh = pv.PolyData(np.zeros((6 * n, 3)), lines=lines)
            self.sites_mesh.cell_data["rgb"] = (np.tile(AXIS_COLORS, (n, 1)) * 255).astype(np.uint8)
            plotter.add_mesh(
                self.sites_mesh, scalars="rgb", rgb=True, line_width=2, lighting=False, name="sites"
            )
        if ground:
            plotter.add_mesh(
                ground_grid(pts, up),
                color=GROUND_COLOR,
                line_width=1,
                lighting=False,
                name="ground",
            )
        self.q: np.ndarray | None = None

    def update(self, q) -> None:
        """Pose the meshes at joint vector ``q`` (dof,) [rad or m]."""
        q = self.figure.check_q(q)
        P, R = self.kin.links(q)
        for k, actor in self.mesh_actors:
            if k >= 0:
                M = np.eye(4)
                M[:3, :3], M[:3, 3] = R[k], P[k]
                actor.user_matrix = M
        SP = SR = None
        if len(self.stub_ids) or self.sites_mesh is not None:
            SP, SR = self.kin.sites(q)
        if len(self.link_ids) + len(self.stub_ids):
            a = np.concatenate([P[self.parents[self.link_ids]], P[self.stub_joints]])
            b = (
                np.concatenate([P[self.link_ids], SP[self.stub_ids]])
                if len(self.stub_ids)
                else P[self.link_ids]
            )
            points, normals = _tube_points(self.links.t, a, b, self.link_radius)
            self.links.set(points, normals=normals)
        rgb = nearness_colors(limit_nearness(self.figure, q))
        unit = self.joints.t[None]  # a unit sphere's points are its normals
        self.joints.set(
            P[:, None, :] + self.joint_radius * unit,
            rgb,
            np.broadcast_to(unit, (len(P), *self.joints.t.shape)),
        )
        if self.sites_mesh is not None:
            SP, SR = SP[self.triad_ids], SR[self.triad_ids]
            tips = SP[:, None, :] + self.site_length * SR.transpose(0, 2, 1)  # (S, 3 axes, 3)
            seg = np.stack([np.repeat(SP[:, None, :], 3, axis=1), tips], axis=2)  # (S, 3, 2, 3)
            self.sites_mesh.points = seg.reshape(-1, 3)
        self.q = q


def ground_grid(points: np.ndarray, up: str, lines: int = 11):
    """A square grid of ``lines`` × ``lines`` lines under ``points``, perpendicular to ``up``."""
    pv = pyvista()
    fwd, left, upv = basis(up)
    pts = np.asarray(points, dtype=float)
    centre = (pts.min(axis=0) + pts.max(axis=0)) / 2
    half = 0.75 * max(float(np.ptp(pts, axis=0).max()), 0.2)
    step = _nice_step(2 * half / (lines - 1))
    n = int(np.ceil(half / step))
    c = centre - (centre @ upv) * upv + ground_level(pts, up) * upv
    c = c - ((c @ fwd) % step) * fwd - ((c @ left) % step) * left  # grid lines on multiples of step
    ticks = np.arange(-n, n + 1) * step
    ends = []
    for t in ticks:
        ends += [
            c + t * fwd - n * step * left,
            c + t * fwd + n * step * left,
            c + t * left - n * step * fwd,
            c + t * left + n * step * fwd,
        ]
    ends = np.array(ends)
    cells = np.concatenate([[2, 2 * i, 2 * i + 1] for i in range(len(ends) // 2)])
    return pv.PolyData(ends, lines=cells)


def _nice_step(raw: float) -> float:
    """1, 2 or 5 times a power of ten, at least ``raw``."""
    e = 10.0 ** np.floor(np.log10(raw))
    for m in (1.0, 2.0, 5.0, 10.0):
        if m * e >= raw:
            return float(m * e)
    return float(10 * e)


def _tube_template(sides: int) -> tuple[np.ndarray, np.ndarray]:
    """An open unit cylinder along z from 0 to 1: (points (2·sides, 3), quad faces)."""
    phi = 2 * np.pi * np.arange(sides) / sides
    ring = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    pts = np.concatenate([np.c_[ring, np.zeros(sides)], np.c_[ring, np.ones(sides)]])
    faces = np.concatenate(
        [[4, i, (i + 1) % sides, sides + (i + 1) % sides, sides + i] for i in range(sides)]
    )
    return pts, faces


def _tube_points(t: np.ndarray, a: np.ndarray, b: np.ndarray, radius: float):
    """Template ``t`` placed between each pair of rows of ``a`` and ``b`` (n, 3).

    Returns the points and the outward normals, each (n, m, 3).
    """
    v = b - a
    length = np.linalg.norm(v, axis=1)
    d = np.where(length[:, None] > 1e-12, v / np.maximum(length, 1e-12)[:, None], [0.0, 0.0, 1.0])
    e1, e2 = perpendicular_pair(d)
    radial = t[None, :, 0:1] * e1[:, None, :] + t[None, :, 1:2] * e2[:, None, :]
    return a[:, None, :] + radius * radial + t[None, :, 2:3] * v[:, None, :], radial
