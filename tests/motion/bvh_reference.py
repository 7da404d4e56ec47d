"""Independent readings of a BVH file, for the export tests (none of nlpik's own code).

* :func:`bvhio_positions`: the ``bvhio`` package (an independent BVH reader) — joint names,
  channels, frame count, frame time, and the world position of every joint per frame.  bvhio
  keeps its numbers in single precision (PyGLM ``vec3``/``quat``), so its positions agree to
  about 1e-7 of the figure's size, not 1e-9.
* :func:`float64_frames`: the world frame of every joint and End Site per frame in double
  precision, read with the conventions bvhio and Blender's importer use — a joint's position
  channels *replace* its OFFSET components, rotations turn intrinsically in channel order
  (v_parent = T(offset, position) · R(c₁) R(c₂) R(c₃) v) — written here from the format
  description, so the 1e-9 checks stand on a second reading of the file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation


def bvhio_positions(path: Path) -> tuple[dict, dict[str, np.ndarray]]:
    """(header, name -> world positions (N, 3) [file units]) read by bvhio."""
    import bvhio

    bvh = bvhio.readAsBvh(str(path))
    layout = bvh.Root.layout()
    header = {
        "frames": bvh.FrameCount,
        "frame_time": bvh.FrameTime,
        "channels": {j.Name: list(j.Channels) for j, _, _ in layout},
    }
    root = bvhio.readAsHierarchy(str(path))
    joints = [j for j, _, _ in root.layout()]
    out = {j.Name: np.zeros((bvh.FrameCount, 3)) for j in joints}
    for f in range(bvh.FrameCount):
        root.loadPose(f, recursive=True)
        for j in joints:
            out[j.Name][f] = np.array(j.PositionWorld)
    return header, out


def float64_frames(path: Path) -> tuple[dict, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """(header, name -> (R (N, 3, 3), p (N, 3) [file units])) for every joint and End Site
    (named ``<joint>/End Site``), and the header: frames, frame time, offsets, channels."""
    words = path.read_text().split()
    pos = words.index("HIERARCHY") + 1
    nodes: list[dict] = []

    def node(parent: int | None) -> None:
        nonlocal pos
        keyword, name = words[pos], words[pos + 1]
        assert keyword in ("ROOT", "JOINT") and words[pos + 2] == "{", words[pos : pos + 3]
        assert words[pos + 3] == "OFFSET", f"{name}: OFFSET must come first"
        me = len(nodes)
        nodes.append(
            {"name": name, "parent": parent, "offset": np.array(words[pos + 4 : pos + 7], float)}
        )
        assert words[pos + 7] == "CHANNELS", f"{name}: no CHANNELS line"
        n = int(words[pos + 8])
        nodes[me]["channels"] = words[pos + 9 : pos + 9 + n]
        pos += 9 + n
        has_joint = False
        while words[pos] != "}":
            if words[pos] == "JOINT":
                has_joint = True
                node(me)
            else:
                assert words[pos : pos + 4] == ["End", "Site", "{", "OFFSET"], words[pos : pos + 4]
                assert not has_joint, f"{name}: End Site beside child joints"
                nodes.append(
                    {
                        "name": f"{name}/End Site",
                        "parent": me,
                        "offset": np.array(words[pos + 4 : pos + 7], float),
                        "channels": [],
                    }
                )
                assert words[pos + 7] == "}"
                pos += 8
                assert words[pos] == "}", f"{name}: End Site must be the last item"
        pos += 1

    node(None)
    assert words[pos] == "MOTION" and words[pos + 1] == "Frames:", words[pos : pos + 2]
    n_frames = int(words[pos + 2])
    assert words[pos + 3 : pos + 5] == ["Frame", "Time:"]
    frame_time_text = words[pos + 5]
    width = sum(len(n["channels"]) for n in nodes)
    values = np.array(words[pos + 6 :], float).reshape(n_frames, width)
    frames: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    col = 0
    for nd in nodes:
        R = np.tile(np.eye(3), (n_frames, 1, 1))
        t = np.tile(nd["offset"], (n_frames, 1))
        for ch in nd["channels"]:
            axis = "XYZ".index(ch[0])
            if ch.endswith("position"):
                t[:, axis] = values[:, col]
            else:
                R = (
                    R
                    @ Rotation.from_euler(ch[0], values[:, col : col + 1], degrees=True).as_matrix()
                )
            col += 1
        if nd["parent"] is None:
            frames[nd["name"]] = (R, t)
        else:
            Rp, pp = frames[nodes[nd["parent"]]["name"]]
            frames[nd["name"]] = (Rp @ R, pp + np.einsum("nij,nj->ni", Rp, t))
    header = {
        "frames": n_frames,
        "frame_time_text": frame_time_text,
        "nodes": {nd["name"]: nd for nd in nodes},
    }
    return header, frames
