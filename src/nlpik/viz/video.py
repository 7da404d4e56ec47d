"""Videos (MP4 or GIF, by the file's suffix) of joint-vector frames, and of a solve's iterates.

Frames are rendered off screen by one :class:`~nlpik.viz.image.Renderer` whose camera frames
every pose of the clip, and written through imageio (the ``media`` extra): GIF with its Pillow
plugin, MP4 (H.264) with imageio-ffmpeg, which brings its own ffmpeg binary.  MP4 needs an even
width and height (the yuv420p pixel format halves the colour resolution).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from nlpik.figure.figure import Figure
from nlpik.files import atomic_path
from nlpik.goals.base import Goal
from nlpik.viz.backend import VizError, check_size
from nlpik.viz.sheet import check_frames, clip_renderer

VIDEO_SUFFIXES = (".mp4", ".gif")


def write_video(
    figure: Figure,
    frames,
    path: str | Path,
    fps: float = 30,
    size=(640, 480),
    goals=None,
    captions=None,
    tolerances: dict | None = None,
    panel=None,
    view: tuple[float, float] | None = None,
    trails=(),
) -> Path:
    """Render ``frames`` (N, dof) joint vectors [rad or m] of ``figure`` into ``path``.

    Args:
        figure: the figure.
        frames: (N, dof) array, one joint vector per frame.
        path: ``.mp4`` or ``.gif``; its folder is created if needed.
        fps: frames per second.
        size: (width, height) [px] of the 3D view.
        goals: one list of goals (or (goal, hard) pairs) for every frame, or a list of N such
            lists (the same kinds in each; targets may move).
        captions: None or N strings, written at the top left of each frame.
        tolerances: success tolerances for the goal markers' met / missed colours.
        panel: optional ``callable(i) -> (height, w, 3) uint8`` drawn right of frame ``i``.
        view: (azimuth, elevation) [deg] of the camera about the figure's up axis from its front
            and above the horizontal; default the framing camera's.
        trails: site names whose paths over all frames are drawn as grey polylines.

    Returns:
        ``path``.  Raises :class:`VizError` for a bad suffix, size, fps, frame array or list length.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise VizError(f"{path}: a video is .mp4 or .gif; got {path.suffix or 'no suffix'!r}")
    w, h = check_size(size)
    if suffix == ".mp4" and (w % 2 or h % 2):
        raise VizError(f"{path}: MP4 needs an even width and height; got {w}x{h}")
    if not (isinstance(fps, (int, float)) and np.isfinite(fps) and fps > 0):
        raise VizError(f"fps must be a positive number; got {fps!r}")
    q = check_frames(figure, frames)
    n = q.shape[0]
    per_frame = _per_frame_goals(goals, n)
    if captions is not None and (isinstance(captions, str) or len(captions) != n):
        raise VizError(
            f"captions must be a list of {n} strings (one per frame); got "
            f"{'a string' if isinstance(captions, str) else len(captions)}"
        )
    for site in trails:
        figure.site(site)  # an unknown site: the error lists the valid ones
    with atomic_path(path) as tmp:
        _frames_to(
            tmp, fps, figure, q, (w, h), per_frame, captions, view, trails, tolerances, panel
        )
    return path


def _frames_to(path, fps, figure, q, size, per_frame, captions, view, trails, tolerances, panel):
    """Render the frames into the video file ``path``."""
    w, h = size
    n = q.shape[0]
    writer = video_writer(path, fps)
    try:
        first = per_frame[0] if per_frame else None
        with clip_renderer(figure, q, (w, h), first, tolerances, view, trails) as r:
            for i in range(n):
                img = r.frame(
                    q[i],
                    per_frame[i] if per_frame else None,
                    captions[i] if captions is not None else None,
                )
                if panel is not None:
                    img = np.concatenate([img, panel(i)], axis=1)
                writer.append_data(img)
    finally:
        writer.close()


def _per_frame_goals(goals, n: int) -> list | None:
    """None, or a list of n goal lists."""
    if goals is None or len(goals) == 0:
        return None
    first = goals[0]
    shared = isinstance(first, Goal) or (
        isinstance(first, tuple) and len(first) == 2 and isinstance(first[0], Goal)
    )
    if shared:
        return [goals] * n
    if len(goals) != n:
        raise VizError(
            f"goals: give one list for all frames or one list per frame ({n}); "
            f"got {len(goals)} lists"
        )
    return list(goals)


def check_video_writer(path) -> None:
    """Raise :class:`VizError` (one line) if this machine cannot encode ``path``'s format."""
    try:
        import imageio.v2  # noqa: F401
    except ImportError:
        raise VizError("videos need imageio: pip install 'nlpik[media]'") from None
    if Path(path).suffix.lower() == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise VizError(
                f"{path}: MP4 needs imageio-ffmpeg (pip install 'nlpik[media]'); "
                "a .gif needs only imageio"
            ) from None


def video_writer(path: Path, fps: float):
    """An imageio writer for ``path`` (.gif or .mp4, its folder made) at ``fps``; close it after."""
    check_video_writer(path)  # imageio, and imageio-ffmpeg's binary for MP4
    import imageio.v2 as imageio

    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        return imageio.get_writer(path, mode="I", duration=1000.0 / fps, loop=0)
    return imageio.get_writer(
        path, fps=fps, codec="libx264", quality=7, macro_block_size=2, ffmpeg_log_level="error"
    )


def objective_panel(objective, size, current_color: str = "#d62d9c"):
    """``callable(i) -> image``: the objective curve against iteration, iterate ``i`` marked.

    Images are (height, width, 3) uint8 for ``size`` = (width, height) [px] (matplotlib, Agg).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure as MplFigure

    w, h = check_size(size)
    f = np.asarray(objective, dtype=float)
    it = np.arange(len(f))
    dpi = 100
    fig = MplFigure(figsize=(w / dpi, h / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    positive = f[np.isfinite(f) & (f > 0)]
    ax.plot(it, f, "-", color="#3a5f9a", lw=1.5)
    if len(positive) and positive.max() / max(positive.min(), 1e-300) > 100:
        ax.set_yscale("log")
    (dot,) = ax.plot([0], [f[0]], "o", color=current_color, ms=7)
    ax.set_xlabel("iteration", fontsize=8)
    ax.set_ylabel("objective f", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()

    def draw(i: int) -> np.ndarray:
        dot.set_data([it[i]], [f[i]])
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    return draw


def write_solve_video(
    figure: Figure,
    history,
    goals,
    path: str | Path,
    fps: float = 10,
    size=(640, 480),
    tolerances: dict | None = None,
    title: str = "",
) -> Path:
    """The iterates of a solve as a video, the objective curve beside them.

    Left the figure with its goals, right the objective curve with the current iterate marked
    (each half of ``size``'s width).

    ``history`` is a :class:`~nlpik.solvers.result.History` whose ``q`` holds the iterates (solve
    with the setting ``history_q=True``).
    """
    q = getattr(history, "q", None)
    if q is None or len(q) == 0:
        raise VizError(
            "the solve's history holds no iterates; solve with settings {'history_q': True}"
        )
    w, h = check_size(size)
    if Path(path).suffix.lower() == ".mp4" and (w % 2 or h % 2):
        raise VizError(f"{path}: MP4 needs an even width and height; got {w}x{h}")
    left = w // 2 - (w // 2) % 2
    q = np.asarray(q, dtype=float)
    keep = np.all(np.isfinite(q), axis=1)  # an iterate a back end could not evaluate is left out
    if not keep.any():
        raise VizError("the solve's history holds no finite iterate")
    f = np.asarray(history.objective, dtype=float)[keep]
    its = np.asarray(history.iteration)[keep]
    captions = [f"{title}iteration {int(k)}  f = {v:.3g}" for k, v in zip(its, f, strict=True)]
    return write_video(
        figure,
        q[keep],
        path,
        fps,
        (left, h),
        goals,
        captions,
        tolerances,
        panel=objective_panel(f, (w - left, h)),
    )
