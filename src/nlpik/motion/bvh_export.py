"""Write any figure and its frames as a standard Biovision Hierarchy (BVH) file.

What other tools read (CMU's motion-capture files, Blender's importer, bvhio): one ``ROOT``,
every ``JOINT`` with a ``CHANNELS`` line (``CHANNELS 0`` where it does not move), ``End Site``
only where a joint has no child joints, frame values in degrees and file units.  Every nlpik
joint becomes one BVH joint of the same name, written exactly, whatever its axes and origin:

* the joint's local frame is T(origin_xyz) R(origin_quat) T_motion(θ); its rotation
  R(origin_quat) · R_motion(θ) is written as rotation channels and its translation as OFFSET
  (and position channels where it slides);
* a revolute joint about coordinate axes at an unrotated origin keeps one channel per axis, in
  axis order (its coordinates are the channel values); any other rotation — a rotated origin
  (URDF ``rpy``), an arbitrary axis, a ball joint — is three Euler channels of the whole local
  rotation, in the Tait–Bryan order whose middle angle stays farthest from ±90° over the clip
  (``Z X Y`` unless that order nears gimbal lock), each frame's angles nearest the previous;
* a prismatic joint writes its translation as position channels with the OFFSET zero along
  them, so readers that add the channels to the OFFSET (nlpik) and readers that replace it
  (Blender, bvhio) agree; a joint ``N_position`` whose one child is the revolute ``N`` at its
  origin (what nlpik's importer makes of a joint with position and rotation channels) is
  written back as that one BVH joint;
* mimic joints get channels of their own with their computed values;
* a site is the ``End Site`` of its link when the link has no child joints and that one site
  (without rotation); every other site is a joint of its own name with ``CHANNELS 0`` (or three
  constant rotation channels for a rotated site) at the site's offset;
* a figure with several root joints or world sites gets a ``ROOT world`` joint above them.

Units: offsets and positions divided by ``scale`` (metres per file unit, default 0.01: cm),
rotations in degrees; numbers in the shortest form that reads back as the same double.  nlpik's
importer (:func:`nlpik.figure.bvh.load_bvh`) reads the file back with the same link frames.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nlpik.errors import MotionError
from nlpik.figure.figure import Figure
from nlpik.figure.joint import Joint, Site
from nlpik.files import atomic_path
from nlpik.motion.joint_rotation import principal_angles, track_angles
from nlpik.spatial import quat_from_axis_angle, quat_multiply, quat_to_matrix
from nlpik.spatial.rotation_vector import rotvec_to_quat

_LETTERS = "XYZ"
_UNIT = {(1.0, 0.0, 0.0): "X", (0.0, 1.0, 0.0): "Y", (0.0, 0.0, 1.0): "Z"}
#: Euler orders tried for a joint's rotation, the usual BVH order first.
EULER_ORDERS = ("ZXY", "ZYX", "YXZ", "YZX", "XYZ", "XZY")
_SAFE_MIDDLE = np.radians(60.0)  # ZXY is kept while its middle angle stays within ±60°


@dataclass
class _Node:
    """One BVH joint: its OFFSET [m], channel names, their values per frame (file units)."""

    name: str
    offset: np.ndarray
    channels: list[str] = field(default_factory=list)
    values: list[np.ndarray] = field(default_factory=list)
    end: np.ndarray | None = None
    children: list[_Node] = field(default_factory=list)


def _num(x: float) -> str:
    """The shortest decimal that reads back as the same double (``0.04``, not 0.0400…036)."""
    v = float(x)
    return "0" if v == 0 else repr(v)


def _unit_letters(axes) -> str | None:
    """``"ZX"`` for axes z, x; None if an axis is not a positive coordinate axis or repeats."""
    out = ""
    for a in axes:
        letter = _UNIT.get(tuple(float(round(v, 15)) for v in a))
        if letter is None or letter in out:
            return None
        out += letter
    return out


def _identity(quat) -> bool:
    return bool(np.max(np.abs(np.asarray(quat) - (1.0, 0.0, 0.0, 0.0))) <= 1e-15)


def euler_channels(quats: np.ndarray) -> tuple[str, np.ndarray]:
    """(order, angles ``(N, 3)`` [rad]) of intrinsic Euler angles for rotations ``(N, 4)``
    (w, x, y, z): the order of :data:`EULER_ORDERS` whose middle angle keeps farthest from ±90°
    (``ZXY`` while it stays within ±60°), each frame's set nearest the previous."""
    best = None
    for order in EULER_ORDERS:
        axes = np.array([np.eye(3)[_LETTERS.index(c)] for c in order])
        middle = float(np.max(np.abs(principal_angles(axes, quats)[:, 1])))
        if best is None or middle < best[1]:
            best = (order, middle, axes)
        if order == "ZXY" and middle <= _SAFE_MIDDLE:
            break
    order, _, axes = best
    return order, track_angles(axes, quats, principal_angles(axes, quats[0]))


def _motion_quat(j: Joint, coords: np.ndarray) -> np.ndarray:
    """The joint's motion rotation ``(N, 4)`` for its coordinates ``(N, dof)``."""
    n = len(coords)
    if j.type == "ball":
        return rotvec_to_quat(coords)
    q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    if j.type == "revolute":
        for k, axis in enumerate(j.axes):
            q = quat_multiply(q, quat_from_axis_angle(np.asarray(axis), coords[:, k]))
    return q


def _add_rotation(node: _Node, j: Joint, coords: np.ndarray) -> None:
    """Rotation channels for R(origin_quat) · R_motion(θ) of ``j`` (none for no rotation)."""
    if j.type == "revolute" and _identity(j.origin_quat):
        letters = _unit_letters(j.axes)
        if letters is not None:  # the coordinates are the channel values
            node.channels += [f"{c}rotation" for c in letters]
            node.values += [np.degrees(coords[:, k]) for k in range(len(letters))]
            return
    if j.type in ("fixed", "prismatic") and _identity(j.origin_quat):
        return
    q = quat_multiply(np.asarray(j.origin_quat), _motion_quat(j, coords))
    order, angles = euler_channels(q)
    node.channels += [f"{c}rotation" for c in order]
    node.values += [np.degrees(angles[:, k]) for k in range(3)]


def _add_translation(node: _Node, j: Joint, coords: np.ndarray, scale: float) -> None:
    """Position channels of a prismatic ``j``, the OFFSET zero along them."""
    origin = np.asarray(j.origin_xyz)
    letters = _unit_letters(j.axes) if _identity(j.origin_quat) else None
    if letters is None:  # any axes, rotated origin: the whole translation on X, Y, Z
        R = quat_to_matrix(j.origin_quat)
        t = origin + (coords @ np.asarray(j.axes)) @ R.T
        letters, coords = "XYZ", t
    else:
        coords = coords + origin[[_LETTERS.index(c) for c in letters]]
    for k, c in enumerate(letters):
        node.offset[_LETTERS.index(c)] = 0.0
        node.channels.append(f"{c}position")
        node.values.append(coords[:, k] / scale)


def _merged(figure: Figure) -> dict[str, str]:
    """Prismatic joint name → the revolute child written with it as one BVH joint."""
    out = {}
    for j in figure.joints:
        kids = figure.children.get(j.name, ())
        if (
            j.type == "prismatic"
            and j.name.endswith("_position")
            and len(kids) == 1
            and _identity(j.origin_quat)
        ):
            k = figure.joint(kids[0])
            if (
                k.name == j.name[: -len("_position")]
                and k.type == "revolute"
                and not any(k.origin_xyz)
                and _identity(k.origin_quat)
            ):
                out[j.name] = k.name
    return out


def _site_node(s: Site, name: str, n: int, scale: float) -> _Node:
    """A joint for a site that cannot be an End Site: its offset, its rotation as constants."""
    node = _Node(name, np.asarray(s.xyz) / scale)
    if not _identity(s.quat):
        order, angles = euler_channels(np.tile(np.asarray(s.quat), (n, 1)))
        node.channels += [f"{c}rotation" for c in order]
        node.values += [np.degrees(angles[:, k]) for k in range(3)]
    return node


def _tree(figure: Figure, values: np.ndarray, scale: float) -> _Node:
    """The BVH joints of ``figure`` at full joint vectors ``values`` ``(N, full dof)``."""
    n = len(values)
    merged = _merged(figure)
    inner = set(merged.values())
    taken = {j.name for j in figure.joints}
    sites: dict[str | None, list[Site]] = {}
    for s in figure.sites:
        if s.parent is not None and s.name == f"{s.parent}_site" and not any(s.xyz):
            if _identity(s.quat):
                continue  # nlpik's importer makes these itself
        sites.setdefault(s.parent, []).append(s)

    def site_nodes(link: str | None, leaf: bool, node: _Node | None) -> list[_Node]:
        here = sites.get(link, [])
        if leaf and node is not None and len(here) == 1 and _identity(here[0].quat):
            node.end = np.asarray(here[0].xyz) / scale
            return []
        out = []
        for s in here:
            name = s.name
            while name in taken:
                name += "_site"
            taken.add(name)
            out.append(_site_node(s, name, n, scale))
        return out

    def build(j: Joint) -> _Node:
        chain = [j] + ([figure.joint(merged[j.name])] if j.name in merged else [])
        last = chain[-1]
        node = _Node(last.name, np.asarray(j.origin_xyz, dtype=float) / scale)
        if j.type == "prismatic":
            _add_translation(node, j, values[:, figure.full_slice(j.name)], scale)
        for part in chain:
            _add_rotation(node, part, values[:, figure.full_slice(part.name)])
        kids = [figure.joint(c) for c in figure.children.get(last.name, ()) if c not in inner]
        node.children = [build(k) for k in kids]
        node.children += site_nodes(last.name, not kids, node)
        return node

    roots = [build(j) for j in figure.joints if j.parent is None]
    world_sites = site_nodes(None, False, None)
    if len(roots) == 1 and not world_sites:
        return roots[0]
    name = "world"
    while name in taken:
        name += "_"
    return _Node(name, np.zeros(3), children=roots + world_sites)


def bvh_text(figure: Figure, frames, frame_time: float, scale: float = 0.01) -> str:
    """The BVH file for ``figure`` and ``frames`` ``(N, dof)`` [rad, m], ``frame_time`` [s].

    Raises:
        MotionError: a bad frame array, frame_time or scale.
    """
    frames = figure.check_q(np.atleast_2d(np.asarray(frames, dtype=float)), "BVH export: frames")
    check_frame_time(frame_time)
    if not (np.isfinite(scale) and scale > 0):
        raise MotionError(
            f"BVH export: scale must be a positive number (metres per file unit); got {scale!r}"
        )
    if not figure.joints:
        raise MotionError(f"BVH export: figure {figure.name!r} has no joints")
    root = _tree(figure, figure.expand(frames), float(scale))
    lines = ["HIERARCHY"]
    columns: list[np.ndarray] = []

    def write(node: _Node, depth: int) -> None:
        pad = "\t" * depth
        lines.append(f"{pad}{'ROOT' if depth == 0 else 'JOINT'} {node.name}")
        lines.append(pad + "{")
        lines.append(f"{pad}\tOFFSET " + " ".join(_num(v) for v in node.offset))
        lines.append(
            f"{pad}\tCHANNELS {len(node.channels)}" + "".join(f" {c}" for c in node.channels)
        )
        columns.extend(node.values)
        for child in node.children:
            write(child, depth + 1)
        if node.end is not None:
            lines.extend([f"{pad}\tEnd Site", pad + "\t{"])
            lines.extend([f"{pad}\t\tOFFSET " + " ".join(_num(v) for v in node.end), pad + "\t}"])
        lines.append(pad + "}")

    write(root, 0)
    lines += ["MOTION", f"Frames: {len(frames)}", f"Frame Time: {_num(frame_time)}"]
    table = np.stack(columns, axis=1) if columns else np.zeros((len(frames), 0))
    lines += [" ".join(_num(v) for v in row) for row in table]
    return "\n".join(lines) + "\n"


def check_frame_time(frame_time) -> float:
    """A positive, finite frame time [s], or a one-line :class:`MotionError`."""
    try:
        t = float(frame_time)
    except (TypeError, ValueError):
        t = float("nan")
    if not (np.isfinite(t) and t > 0):
        raise MotionError(
            f"BVH export: frame_time must be a positive number of seconds; got {frame_time!r}"
        )
    return t


def write_bvh(
    figure: Figure, frames, frame_time: float, path: str | Path, scale: float = 0.01
) -> Path:
    """Write :func:`bvh_text` to ``path`` (whole or not at all); returns the path."""
    path = Path(path)
    text = bvh_text(figure, frames, frame_time, scale)
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return path
