"""Render a clip to MP4 or GIF through :mod:`nlpik.viz` (pyvista, off screen), written with imageio.

The figure is drawn as in ``nlpik render`` (tubes, limit-coloured joints, site triads, ground),
with the trails of chosen sites over the whole clip as polylines, a caption per frame (clip,
time, frame, and a red "IK FAILED" / "clamped" flag where the frame is not as asked), and one
camera for the whole clip that frames every frame.  Needs the ``media`` extra: imageio (GIF
through Pillow) and imageio-ffmpeg for MP4.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from nlpik.errors import MotionError, NlpikError

VIDEO_FORMATS = (".mp4", ".gif")


def _captions(clip) -> list[str]:
    ok = clip.diagnostics.get("ok")
    flag = "IK FAILED" if "status" in clip.diagnostics else "clamped"
    return [
        f"{clip.name} · {clip.figure.name} · t = {clip.times[k]:.2f} s · frame "
        f"{k + 1}/{clip.n_frames}" + ("" if ok is None or ok[k] else f"   {flag}")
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
    fig = clip.figure
    for s in trail:
        fig.site(s)  # an unknown site: the error lists the valid ones
    try:
        import pyvista

        from nlpik.kinematics import kinematics
        from nlpik.viz.camera import frame_points
        from nlpik.viz.image import Renderer
        from nlpik.viz.scene import figure_points
        from nlpik.viz.video import video_writer

        writer = video_writer(path, rate)
        try:
            with Renderer(fig, (w, h), poses=clip.frames) as r:
                r.set_camera(frame_points(figure_points(fig, clip.frames), r.up, w / h, azim, elev))
                if trail:
                    S, _ = kinematics(fig).sites(clip.frames)  # (N, S, 3)
                    for s in trail:
                        line = pyvista.lines_from_points(S[:, fig.site_index[s]])
                        r.plotter.add_mesh(line, color="#7f7f7f", line_width=2)
                for q, caption in zip(clip.frames, _captions(clip), strict=True):
                    writer.append_data(r.frame(q, caption=caption))
        finally:
            writer.close()
    except NlpikError as exc:
        if isinstance(exc, MotionError):
            raise
        raise MotionError(f"{path}: {exc}") from None
    return path
