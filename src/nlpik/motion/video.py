"""Render a clip to MP4 or GIF: a matplotlib stick figure per frame, written with imageio.

One line per link (parent joint origin → joint origin), the sites as dots, and optionally the
trail of chosen sites over the clip.  The camera and the axes box are fixed over the whole clip
(the box holds every frame), so the figure moves in a still scene.  Needs the ``media`` extra:
imageio (GIF through Pillow) and imageio-ffmpeg for MP4.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from nlpik.errors import MotionError

VIDEO_FORMATS = (".mp4", ".gif")


def _frames_rgb(
    clip, size: tuple[int, int], elev: float, azim: float, trail: tuple[str, ...], dpi: int = 100
):
    """Yield one ``(h, w, 3)`` uint8 image per frame."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure as MplFigure

    from nlpik.kinematics import kinematics

    fig = clip.figure
    kin = kinematics(fig)
    P, _ = kin.links(clip.frames)  # (N, J, 3)
    S, _ = kin.sites(clip.frames) if fig.sites else (np.zeros((clip.n_frames, 0, 3)), None)
    pts = np.concatenate([P.reshape(-1, 3), S.reshape(-1, 3)])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre, half = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 1e-3) * 1.05
    w, h = size
    mfig = MplFigure(figsize=(w / dpi, h / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(mfig)
    ax = mfig.add_axes((0, 0, 1, 0.94), projection="3d")
    for i, c in enumerate(centre):
        getattr(ax, "set_" + "xyz"[i] + "lim")(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=elev, azim=azim)
    ax.set_xlabel("x [m]", fontsize=7)
    ax.set_ylabel("y [m]", fontsize=7)
    ax.set_zlabel("z [m]", fontsize=7)
    ax.tick_params(labelsize=6)
    pairs = [
        (fig.joint_index[j.parent], i) for i, j in enumerate(fig.joints) if j.parent is not None
    ]
    links = [
        ax.plot([], [], [], "-", color="tab:blue", lw=2, solid_capstyle="round")[0] for _ in pairs
    ]
    dots = ax.plot([], [], [], "o", color="tab:red", ms=2.5, ls="")[0]
    trails = {s: fig.site_index[s] for s in trail}
    for i in trails.values():
        ax.plot(*S[:, i].T, "-", color="0.6", lw=0.8)
    marks = [ax.plot([], [], [], "o", color="tab:orange", ms=4)[0] for _ in trails]
    title = mfig.suptitle("", fontsize=9)
    ok = clip.diagnostics.get("ok")
    for k in range(clip.n_frames):
        for line, (a, b) in zip(links, pairs, strict=False):
            seg = P[k, [a, b]]
            line.set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
        if S.shape[1]:
            dots.set_data_3d(S[k, :, 0], S[k, :, 1], S[k, :, 2])
        for mark, i in zip(marks, trails.values(), strict=False):
            mark.set_data_3d(S[k, i, :1], S[k, i, 1:2], S[k, i, 2:3])
        flag = (
            ""
            if ok is None or ok[k]
            else "   IK FAILED"
            if "status" in clip.diagnostics
            else "   clamped"
        )
        title.set_text(
            f"{clip.name} · {fig.name} · t = {clip.times[k]:.2f} s · "
            f"frame {k + 1}/{clip.n_frames}{flag}"
        )
        title.set_color("tab:red" if flag else "black")
        canvas.draw()
        img = np.asarray(canvas.buffer_rgba())[..., :3]
        yield np.ascontiguousarray(img)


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
        size: (width, height) [px]; MP4 rounds each up to a multiple of 16.
        elev: camera elevation [deg].
        azim: camera azimuth [deg].
        trail: site names whose paths over the clip are drawn.

    Raises:
        MotionError: an unknown suffix, a bad size or fps, or a missing imageio / imageio-ffmpeg.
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
    try:
        import imageio.v2 as imageio
    except ImportError:
        raise MotionError("writing video needs imageio: pip install 'nlpik[media]'") from None
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise MotionError(
                "writing MP4 needs imageio-ffmpeg: pip install 'nlpik[media]' (or write a .gif)"
            ) from None
        w, h = 16 * -(-w // 16), 16 * -(-h // 16)
    path.parent.mkdir(parents=True, exist_ok=True)
    frames = _frames_rgb(clip, (w, h), elev, azim, tuple(trail))
    if suffix == ".mp4":
        with imageio.get_writer(
            path,
            format="FFMPEG",
            mode="I",
            fps=rate,
            codec="libx264",
            quality=7,
            macro_block_size=16,
            ffmpeg_log_level="error",
        ) as writer:
            for img in frames:
                writer.append_data(img)
    else:
        with imageio.get_writer(
            path, format="GIF", mode="I", duration=round(1000.0 / rate), loop=0
        ) as writer:
            for img in frames:
                writer.append_data(img)
    return path
