"""A clip: times, joint frames, the figure and per-frame diagnostics, with its exports.

Exports: BVH (:mod:`nlpik.motion.bvh_export`; read back by :func:`nlpik.figure.bvh.load_bvh`),
a Parquet or CSV table of the joint frames (one row per frame: ``frame``, ``time``, one column
per joint coordinate named as :attr:`Figure.dof_names`, then the diagnostics), and video
(:func:`nlpik.motion.video.write_clip_video`).

Diagnostics (one value per frame; columns absent where they do not apply):

* ``ok`` — the frame is as asked: IK solved (IK clips), no coordinate clamped (keyframe clips);
* ``status``, ``iterations``, ``solve_time`` [s], ``objective`` — the IK solve of the frame;
* ``error_position`` [m], ``error_orientation`` [rad], ``error_aim`` [rad] — the largest goal
  error of each measure in the frame (recomputed FK);
* ``jump`` [rad or m] — max |θₖ − θₖ₋₁| over the coordinates (0 for the first frame);
* ``clamped``, ``clamp_amount`` — coordinates clamped to their limits, the largest clamp.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from nlpik.errors import MotionError
from nlpik.figure.figure import Figure
from nlpik.files import atomic_path

FRAME_FORMATS = (".parquet", ".csv")


@dataclass(frozen=True, eq=False)
class Clip:
    """An animated figure.

    Attributes:
        name: the clip's name (the config's).
        figure: the figure the frames are for.
        times: ``(N,)`` frame times [s], increasing.
        frames: ``(N, dof)`` joint vectors [rad, m].
        diagnostics: column name → ``(N,)`` array (see the module docstring).
        notes: sentences about how it was made (fallbacks, clamps, failed frames).
        meta: what made it (kind, solver, velocity curve, ...), JSON-ready.
    """

    name: str
    figure: Figure
    times: np.ndarray
    frames: np.ndarray
    diagnostics: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:  # noqa: D105 (checks and normalises the fields)
        t = np.asarray(self.times, dtype=float)
        q = self.figure.check_q(np.asarray(self.frames, dtype=float), f"clip {self.name!r}: frames")
        if q.ndim != 2 or len(q) != len(t) or len(t) == 0:
            raise MotionError(
                f"clip {self.name!r}: need one frame per time; "
                f"got {q.shape} frames for {t.shape} times"
            )
        if np.any(np.diff(t) <= 0):
            raise MotionError(f"clip {self.name!r}: frame times must increase")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "frames", q)
        jump = (
            np.concatenate([[0.0], np.max(np.abs(np.diff(q, axis=0)), axis=1, initial=0.0)])
            if len(q) > 1
            else np.zeros(1)
        )
        diag = {"jump": jump, **{k: np.asarray(v) for k, v in self.diagnostics.items()}}
        for k, v in diag.items():
            if v.shape != t.shape:
                raise MotionError(
                    f"clip {self.name!r}: diagnostic {k!r} has shape {v.shape}; need {t.shape}"
                )
        object.__setattr__(self, "diagnostics", diag)

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return len(self.times)

    @property
    def duration(self) -> float:
        """Time of the last frame [s]."""
        return float(self.times[-1])

    @property
    def fps(self) -> float:
        """Frames per second: the median frame spacing's inverse to 10 significant digits, so
        times made as k / fps give back that fps exactly (24, not 23.999999999999996)."""
        if self.n_frames < 2:
            return 1.0
        return float(f"{1.0 / float(np.median(np.diff(self.times))):.10g}")

    @property
    def frame_time(self) -> float:
        """Seconds between frames, 1 / :attr:`fps` (what a BVH file's ``Frame Time`` holds)."""
        return 1.0 / self.fps

    @property
    def failed_frames(self) -> np.ndarray:
        """Indices of frames whose ``ok`` is false (IK not solved, or clamped)."""
        ok = self.diagnostics.get("ok")
        return np.zeros(0, int) if ok is None else np.flatnonzero(~ok.astype(bool))

    def frame_table(self) -> pd.DataFrame:
        """One row per frame: ``frame``, ``time``, the joint coordinates, then the diagnostics."""
        cols = {"frame": np.arange(self.n_frames), "time": self.times}
        clash = [n for n in self.figure.dof_names if n in cols or n in self.diagnostics]
        if clash:
            raise MotionError(
                f"clip {self.name!r}: joint coordinate name(s) {clash} clash with the table's "
                "frame/time/diagnostic columns"
            )
        cols.update({n: self.frames[:, i] for i, n in enumerate(self.figure.dof_names)})
        cols.update(self.diagnostics)
        return pd.DataFrame(cols)

    def write_frames(self, path: str | Path) -> Path:
        """Write :meth:`frame_table` as Parquet (``.parquet``) or CSV (``.csv``)."""
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in FRAME_FORMATS:
            raise MotionError(
                f"{path}: unknown frames format {path.suffix!r}; valid: {', '.join(FRAME_FORMATS)}"
            )
        table = self.frame_table()
        with atomic_path(path) as tmp:
            if suffix == ".csv":
                table.to_csv(tmp, index=False, float_format="%.17g")
            else:
                table.to_parquet(tmp, index=False)
        return path

    def write_bvh(self, path: str | Path, scale: float = 0.01) -> Path:
        """Write the figure and frames as BVH (``scale`` metres per file unit; frame time 1/fps)."""
        from nlpik.motion.bvh_export import write_bvh

        return write_bvh(self.figure, self.frames, self.frame_time, path, scale)

    def summary(self) -> dict:
        """Frames, IK successes, failed frames, largest joint jump, time per frame, clamps."""
        d = self.diagnostics
        out = {
            "name": self.name,
            "figure": self.figure.name,
            "dof": self.figure.dof,
            "frames": self.n_frames,
            "duration": self.duration,
            "fps": self.fps,
            "largest_jump": float(d["jump"].max()),
            "largest_jump_frame": int(d["jump"].argmax()),
        }
        if "status" in d:
            ok = d["ok"].astype(bool)
            out.update(
                ik_successes=int(ok.sum()),
                failed_frames=self.failed_frames.tolist(),
                median_solve_time=float(np.median(d["solve_time"])),
                total_solve_time=float(np.sum(d["solve_time"])),
                median_iterations=float(np.median(d["iterations"])),
            )
        if "clamped" in d:
            out.update(
                clamped_frames=int((d["clamped"] > 0).sum()),
                largest_clamp=float(d["clamp_amount"].max()),
            )
        return out


def read_frames(path: str | Path) -> pd.DataFrame:
    """Read a frames table written by :meth:`Clip.write_frames`."""
    path = Path(path)
    if path.suffix.lower() == ".csv":
        return pd.read_csv(path)
    return pd.read_parquet(path)
