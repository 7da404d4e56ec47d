"""Render a clip to MP4 or GIF, or chosen frames of it to a PNG contact sheet, through
:mod:`nlpik.viz` (pyvista, off screen); videos are written with imageio.

The figure is drawn as in ``nlpik render`` (tubes, limit-coloured joints, site triads, ground),
with the trails of chosen sites over the whole clip as polylines, a caption per frame (clip,
time, frame, and a red "IK FAILED" / "clamped" flag where the frame is not as asked), and one
camera for the whole clip that frames every frame (the sheet's tiles use the same).  Videos need
the ``media`` extra: imageio (GIF through Pillow) and imageio-ffmpeg for MP4.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from nlpik.errors import MotionError, NlpikError
from nlpik.viz import write_video

VIDEO_FORMATS = (".mp4", ".gif")


def _flagged(clip, k: int, text: str) -> str:
    """``text`` with "IK FAILED" (an IK clip) or "clamped" appended where frame ``k`` is not ok."""
    ok = clip.diagnostics.get("ok")
    if ok is None or ok[k]:
        return text
    return text + ("   IK FAILED" if "status" in clip.diagnostics else "   clamped")


def _captions(clip) -> list[str]:
    return [
        _flagged(
            clip,
            k,
            f"{clip.name} · {clip.figure.name} · t = {clip.times[k]:.2f} s · frame "
            f"{k + 1}/{clip.n_frames}",
        )
        for k in range(clip.n_frames)
    ]


def write_clip_video(
    clip,
    path,
    fps: float | None = None,
    size: tuple[int, int] = (640, 480),
    *,
    elev: float = 15.0,
    azim: float = -60.0,
    trail=(),
) -> Path:
    """Write ``clip`` as an MP4 or GIF at ``path`` (the suffix decides); ``fps`` default the clip's.

    Args:
        clip: a :class:`~nlpik.motion.clip.Clip`.
        path: ``.mp4`` or ``.gif``.
        fps: playback rate [frames/s]; default the clip's own.
        size: (width, height) [px]; MP4 rounds each up to an even number.
        elev: camera elevation above the horizontal [deg].
        azim: camera azimuth about the figure's up axis from its front [deg] (negative: from its
            right).
        trail: site names whose paths over the clip are drawn.

    Raises:
        MotionError: an unknown suffix, a bad size, fps or trail site, a missing imageio /
        imageio-ffmpeg, or a machine that cannot render off screen.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in VIDEO_FORMATS:
        raise MotionError(
            f"{path}: unknown video format {path.suffix!r}; valid: {', '.join(VIDEO_FORMATS)}"
        )
    rate = clip.fps if fps is None else float(fps)
    if not (np.isfinite(rate) and rate > 0):
        raise MotionError(f"video: fps must be a positive number; got {fps!r}")
    w, h = (int(v) for v in size)
    if w < 16 or h < 16:
        raise MotionError(f"video: size must be at least 16 x 16 pixels; got {size!r}")
    if suffix == ".mp4":
        w, h = w + w % 2, h + h % 2
    try:
        return write_video(
            clip.figure,
            clip.frames,
            path,
            rate,
            (w, h),
            captions=_captions(clip),
            view=(azim, elev),
            trails=tuple(trail),
        )
    except NlpikError as exc:  # the renderer's or the figure's (an unknown trail site)
        raise MotionError(f"{path}: {exc}") from None


def write_clip_sheet(
    clip,
    path,
    tiles: int = 8,
    columns: int = 4,
    tile: tuple[int, int] = (400, 320),
    *,
    elev: float = 15.0,
    azim: float = -60.0,
    trail=(),
) -> Path:
    """Write a contact sheet of ``clip`` at ``path`` (PNG): ``tiles`` frames spread evenly over
    the clip, the first and the last included, ``columns`` per row, each captioned with its time
    and frame (and the red flag of :func:`write_clip_video` where the frame is not as asked).

    The camera, view (``elev``, ``azim``) and trails are those of :func:`write_clip_video`, so
    the sheet shows the video's frames.  Raises :class:`MotionError` for a bad suffix, tile
    count, size or trail site, or a machine that cannot render off screen.
    """
    from nlpik.files import atomic_path
    from nlpik.viz.image import png_bytes
    from nlpik.viz.sheet import contact_sheet, sheet_picks

    path = Path(path)
    if path.suffix.lower() != ".png":
        raise MotionError(f"{path}: a contact sheet is a .png; got {path.suffix or 'no suffix'!r}")
    try:
        picks = sheet_picks(clip.n_frames, tiles)
        image = contact_sheet(
            clip.figure,
            clip.frames,
            picks,
            tile,
            columns,
            captions=[
                _flagged(clip, k, f"t = {clip.times[k]:.2f} s · frame {k + 1}/{clip.n_frames}")
                for k in picks
            ],
            view=(azim, elev),
            trails=tuple(trail),
        )
    except NlpikError as exc:  # the renderer's or the figure's (an unknown trail site)
        raise MotionError(f"{path}: {exc}") from None
    with atomic_path(path) as tmp:
        tmp.write_bytes(png_bytes(image))
    return path
