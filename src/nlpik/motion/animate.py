"""A motion config → a :class:`~nlpik.motion.clip.Clip`: keyframed or IK-driven.

Keyframed: the frames are the inbetweens of the keys (:mod:`nlpik.motion.inbetween`); with
``[root]`` the root translation follows its path under its velocity curve over the whole clip
(and, with ``follow``, the root turns with the path).  IK-driven: every frame is solved
(:mod:`nlpik.motion.ik_motion`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from nlpik.figure.bvh import BvhClip
from nlpik.motion.clip import Clip
from nlpik.motion.config import MotionConfig
from nlpik.motion.ik_motion import goals_per_frame, solve_motion
from nlpik.motion.inbetween import clamp, inbetween
from nlpik.motion.root_motion import follow_angles, root_coordinates, root_position
from nlpik.motion.trajectory import frame_times


def animate(
    config: MotionConfig,
    fps: float | None = None,
    progress: Callable[[int, int, object], None] | None = None,
) -> Clip:
    """The clip of ``config`` (``fps`` overrides its rate); ``progress(k, n, result)`` per frame."""
    rate = config.fps if fps is None else fps
    times = frame_times(config.duration, rate, what="motion" if fps is None else "--fps")
    meta = {
        "config": config.path,
        "mode": config.mode,
        "velocity": config.velocity.describe(),
        "fps": rate,
        "duration": config.duration,
    }
    if config.mode == "ik":
        ik = config.ik
        soft, hard = goals_per_frame(config.figure, list(ik.tracks), times, ik.start)
        n = len(times)
        res = solve_motion(
            config.figure,
            soft,
            hard,
            ik.start,
            ik.solver,
            ik.settings,
            ik.warm,
            ik.tolerances,
            progress=None if progress is None else (lambda k, r: progress(k, n, r)),
        )
        failed = np.flatnonzero(~res.diagnostics["ok"])
        notes = [
            f"IK: {n - failed.size}/{n} frames solved by {ik.solver} "
            f"({'warm-started from the previous frame' if ik.warm else 'each from the start pose'})"
        ]
        if failed.size:
            notes.append(
                f"IK failed on {failed.size} frame(s): {failed[:20].tolist()}"
                + (" ..." if failed.size > 20 else "")
            )
        meta.update(
            solver=ik.solver, warm=ik.warm, build_time=res.build_time, setup_time=res.setup_time
        )
        return Clip(
            config.name, config.figure, times, res.frames, res.diagnostics, tuple(notes), meta
        )
    keys = config.keyframes
    root = config.root
    skip = () if root is None else (root.joint,) + ((root.follow,) if root.follow else ())
    ib = inbetween(keys, times, config.velocity, config.rotation, config.scalar, skip=skip)
    frames, notes = ib.frames, list(ib.notes)
    if root is not None:
        fig = config.figure
        joint = fig.joint(root.joint)
        sl = fig.dof_slice(root.joint)
        pos = root.motion.position(times)
        if root.origin == "start":
            pos = pos + root_position(joint, keys.poses[0][sl])
        frames = frames.copy()
        frames[:, sl] = root_coordinates(joint, pos)
        if root.follow:
            rsl = fig.dof_slice(root.follow)
            keyed = inbetween(keys, times, config.velocity, config.rotation, config.scalar).frames[
                :, rsl
            ]
            frames[:, rsl] = follow_angles(
                fig, joint, fig.joint(root.follow), root.motion, times, keyed
            )
        again = clamp(fig, frames, ib.methods, [])
        frames, notes = again.frames, notes + list(again.notes)
        ib = again
        meta.update(root_path=root.motion.path.kind, root_length=root.motion.length)
    diag = {"ok": ib.clamped == 0, "clamped": ib.clamped, "clamp_amount": ib.clamp_amount}
    meta.update(
        rotation=config.rotation, scalar=config.scalar, methods=ib.methods, keys=keys.times.tolist()
    )
    if progress is not None:
        for k in range(len(times)):
            progress(k, len(times), None)
    return Clip(config.name, config.figure, times, frames, diag, tuple(notes), meta)


def clip_from_bvh(bvh: BvhClip, name: str | None = None) -> Clip:
    """A clip of the frames of a BVH file read by :func:`nlpik.figure.bvh.load_bvh`."""
    return Clip(
        name or bvh.figure.name,
        bvh.figure,
        bvh.times,
        np.asarray(bvh.frames),
        {},
        (),
        {"source": bvh.source},
    )
