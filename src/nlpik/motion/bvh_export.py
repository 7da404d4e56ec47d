"""Write a figure and its frames as a Biovision Hierarchy (BVH) file.

The inverse of :func:`nlpik.figure.bvh.load_bvh` (see its mapping): reading the written file
back gives the same joints, link frames and frames within 1e-9.

* Each nlpik joint becomes one BVH joint (``ROOT`` for joints attached to the world) with its
  origin as OFFSET and one channel per axis in axis order: ``Xposition``… for prismatic,
  ``Xrotation``… for revolute joints, none for fixed joints.  A ball joint (rotation-vector
  coordinates) is written as ``Zrotation Xrotation Yrotation`` with the Euler angles of its
  rotation, each frame's nearest the previous frame's (it reads back as a revolute ZXY joint
  with the same link frames); a mimic joint gets its own channels, with its computed values
  (it reads back as a free joint).  A prismatic joint ``N_position``
  whose one child is the revolute joint ``N`` at its origin (what the importer makes of a BVH
  joint with position and rotation channels) is written back as that one BVH joint.
* Sites become ``End Site`` blocks of their link (the importer names them ``<joint>_end``,
  ``<joint>_end2``, …; the importer's ``<joint>_site`` sites are not written, it makes them).
  BVH keeps only their offsets: a site's own rotation is lost.
* Units: offsets and positions divided by ``scale`` (metres per file unit, default 0.01: cm),
  rotations in degrees, 17 significant digits so the round trip is exact to rounding.

BVH cannot hold every nlpik figure: axes must be coordinate axes (x, y or z, positive) and joint
origins translations only.  Anything else is a one-line error naming the joint.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from nlpik.errors import MotionError
from nlpik.figure.coordinates import joint_rotation
from nlpik.figure.figure import Figure
from nlpik.figure.joint import Joint
from nlpik.motion.joint_rotation import principal_angles, track_angles
from nlpik.spatial import quat_from_matrix

_LETTER = {(1.0, 0.0, 0.0): "X", (0.0, 1.0, 0.0): "Y", (0.0, 0.0, 1.0): "Z"}
_BALL_CHANNELS = "ZXY"  # the usual BVH rotation order, for ball joints
_BALL_AXES = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def _num(x: float) -> str:
    return format(float(x), ".17g")


def _letters(j: Joint) -> list[str]:
    if j.type == "ball":
        return list(_BALL_CHANNELS)
    out = []
    for a in j.axes:
        key = tuple(float(round(v, 15)) for v in a)
        if key not in _LETTER:
            raise MotionError(
                f"BVH export: joint {j.name!r} turns about {list(a)}; BVH channels are about "
                "the positive x, y or z axis only"
            )
        out.append(_LETTER[key])
    return out


def _check_origin(j: Joint) -> None:
    if np.max(np.abs(np.asarray(j.origin_quat) - np.array([1.0, 0.0, 0.0, 0.0]))) > 1e-12:
        raise MotionError(
            f"BVH export: joint {j.name!r} has a rotated origin "
            f"(origin_quat {list(j.origin_quat)}); "
            "BVH offsets are translations only"
        )


def _merged(figure: Figure) -> dict[str, str]:
    """Prismatic joint name → the revolute child written with it as one BVH joint."""
    out = {}
    for j in figure.joints:
        kids = figure.children.get(j.name, ())
        if (
            j.type == "prismatic"
            and j.name.endswith("_position")
            and len(kids) == 1
            and kids[0] == j.name[: -len("_position")]
        ):
            k = figure.joint(kids[0])
            at_origin = np.allclose(k.origin_xyz, 0.0, atol=0.0) and k.origin_quat == (
                1.0,
                0.0,
                0.0,
                0.0,
            )
            if k.type == "revolute" and at_origin:
                out[j.name] = k.name
    return out


def bvh_text(figure: Figure, frames, frame_time: float, scale: float = 0.01) -> str:
    """The BVH file for ``figure`` and ``frames`` ``(N, dof)`` [rad, m], ``frame_time`` [s].

    Raises:
        MotionError: a joint BVH cannot express, a bad frame array, frame_time or scale.
    """
    frames = figure.check_q(np.atleast_2d(np.asarray(frames, dtype=float)), "BVH export: frames")
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise MotionError(
            f"BVH export: frame_time must be a positive number of seconds; got {frame_time!r}"
        )
    if not (np.isfinite(scale) and scale > 0):
        raise MotionError(
            f"BVH export: scale must be a positive number (metres per file unit); got {scale!r}"
        )
    merged = _merged(figure)
    inner = set(merged.values())
    values = figure.expand(frames)  # one column per axis of every joint, mimic joints included
    euler: dict[str, int] = {}  # ball joint → its first column among the Euler angles appended
    blocks = [values]
    for j in figure.joints:
        if j.type == "ball":
            sl = figure.full_slice(j.name)
            quats = quat_from_matrix(np.stack([joint_rotation(j, v) for v in values[:, sl]]))
            euler[j.name] = sum(b.shape[1] for b in blocks)
            blocks.append(track_angles(_BALL_AXES, quats, principal_angles(_BALL_AXES, quats[0])))
    values = np.hstack(blocks)
    sites: dict[str, list] = {}
    for s in figure.sites:
        if s.parent is None:
            continue  # a world site has no joint to hang from; BVH cannot keep it
        if s.name == f"{s.parent}_site" and np.allclose(s.xyz, 0.0, atol=0.0):
            continue  # the importer makes these itself
        sites.setdefault(s.parent, []).append(s)
    lines = ["HIERARCHY"]
    columns: list[tuple[int, float]] = []  # (dof index, factor) per MOTION column

    def write(j: Joint, depth: int) -> None:
        _check_origin(j)
        pad = "\t" * depth
        keyword = "ROOT" if j.parent is None else "JOINT"
        chain = [j] + ([figure.joint(merged[j.name])] if j.name in merged else [])
        name = chain[-1].name
        lines.append(f"{pad}{keyword} {name}")
        lines.append(pad + "{")
        lines.append(f"{pad}\tOFFSET " + " ".join(_num(v / scale) for v in j.origin_xyz))
        chans = []
        for part in chain:
            kind = "position" if part.type == "prismatic" else "rotation"
            factor = 1.0 / scale if kind == "position" else 180.0 / np.pi
            start = euler.get(part.name, figure.full_slice(part.name).start)
            for k, letter in enumerate(_letters(part) if part.dof else []):
                chans.append(f"{letter}{kind}")
                columns.append((start + k, factor))
        if chans:
            lines.append(f"{pad}\tCHANNELS {len(chans)} " + " ".join(chans))
        last = chain[-1].name
        for s in sites.get(last, []):
            lines.extend(
                [
                    f"{pad}\tEnd Site",
                    pad + "\t{",
                    f"{pad}\t\tOFFSET " + " ".join(_num(v / scale) for v in s.xyz),
                    pad + "\t}",
                ]
            )
        for child in figure.children.get(last, ()):
            if child not in inner:
                write(figure.joint(child), depth + 1)
        lines.append(pad + "}")

    for j in figure.joints:
        if j.parent is None:
            write(j, 0)
    lines += ["MOTION", f"Frames: {len(frames)}", f"Frame Time: {_num(frame_time)}"]
    idx = np.array([c[0] for c in columns], dtype=int)
    fac = np.array([c[1] for c in columns])
    for q in values:
        lines.append(" ".join(_num(v) for v in q[idx] * fac) if idx.size else "")
    return "\n".join(lines) + "\n"


def write_bvh(
    figure: Figure, frames, frame_time: float, path: str | Path, scale: float = 0.01
) -> Path:
    """Write :func:`bvh_text` to ``path``; returns the path."""
    path = Path(path)
    text = bvh_text(figure, frames, frame_time, scale)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path
