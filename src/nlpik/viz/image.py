"""Images of a posed figure with its goals: :class:`Renderer` and :func:`render_image`.

A :class:`Renderer` owns one off-screen ``pyvista.Plotter`` with a
:class:`~nlpik.viz.scene.FigureScene`, optional :class:`~nlpik.viz.goals.GoalMarkers` and a
fixed camera that frames every pose it is told about (so the frames of a video do not jump).
:meth:`Renderer.frame` returns one RGB image as a ``(height, width, 3)`` uint8 array.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from nlpik.figure.figure import Figure
from nlpik.files import atomic_path
from nlpik.viz.backend import VizError, check_size, plotter, require_rendering
from nlpik.viz.camera import CameraPose, frame_points, up_axis
from nlpik.viz.goals import GoalMarkers, goal_pairs, handle_point
from nlpik.viz.overlay import MARGIN, Layout, backdrop, fit, stack, text_actor
from nlpik.viz.scene import JOINT_KEY, FigureScene, figure_points

#: (width, height) [px] of a report's rest | solved picture: two 800 x 600 panels.
REPORT_SIZE = (1600, 600)


class Renderer:
    """An off-screen view of ``figure``; use as a context manager or call :meth:`close`.

    Args:
        figure: the figure to draw.
        size: (width, height) [px].
        goals: goals or (goal, hard) pairs to draw (their kinds are fixed; targets may change
            per frame).
        poses: joint vectors (dof,) or (N, dof) the camera must frame (default: the rest pose);
            the goals' points are framed too.
        tolerances: success tolerances per error measure, for met / missed.
        labels: write the goals' errors in a legend and the joint colours' key, both in a side
            panel at the right that the scene is kept out of (the caption in a band at the top).
        off_screen: False opens a window (needs a display; see ``nlpik drag``).
        ground: draw the ground grid.
        anti_aliasing: smooth edges (8× multisampling; off for speed: software rendering off
            screen costs about 2.5× as much with it).
        triads: the sites drawn with axis triads: ``"goals"`` (default: the sites the goals
            name), ``"all"``, or a list of site names (``[]``: none).
        key: with ``labels``, the key to the joint spheres' colours (nearness to their limits).
    """

    def __init__(
        self,
        figure: Figure,
        size=(640, 480),
        goals=None,
        poses=None,
        tolerances: dict | None = None,
        labels: bool = True,
        off_screen: bool = True,
        ground: bool = True,
        anti_aliasing: bool = True,
        triads="goals",
        key: bool = True,
    ) -> None:
        if not isinstance(figure, Figure):
            raise VizError(f"Renderer needs a Figure; got {type(figure).__name__}")
        self.size = check_size(size)
        if off_screen:
            require_rendering()
        self.figure = figure
        self.plotter = plotter(self.size, off_screen=off_screen)
        if not anti_aliasing:
            self.plotter.disable_anti_aliasing()
        self.up = up_axis(figure)
        qs = figure.rest if poses is None else np.atleast_2d(np.asarray(poses, dtype=float))
        pts = figure_points(figure, qs)
        self.pairs = goal_pairs(goals)
        handles = [h for h in (handle_point(g) for g, _ in self.pairs) if h is not None]
        framed = np.concatenate([pts, np.array(handles)]) if handles else pts
        if isinstance(triads, str) and triads == "goals":
            triads = list(dict.fromkeys(g.site for g, _ in self.pairs if g.site is not None))
        elif isinstance(triads, str) and triads == "all":
            triads = None
        self.scene = FigureScene(
            figure, self.plotter, self.up, extent_points=framed, ground=ground, triads=triads
        )
        self._font = max(10, self.size[1] // 28)
        legend = bool(labels and self.pairs)
        #: where the scene, the caption and the panel's legend and key go
        self.layout = Layout.of(self.size, legend, bool(labels and key), self._font)
        backdrop(self.plotter.renderer, self.layout)
        self.markers = (
            GoalMarkers(self.plotter, figure, self.pairs, self.scene.size, tolerances, labels)
            if self.pairs
            else None
        )
        self.key, below = self._joint_key() if labels and key else ([], 0.0)
        if self.markers is not None:  # the legend from the panel's top down to the key
            x0, x1, y0, y1 = self.layout.panel_box
            self.markers.area = (x0, x1, y0 + (below + 3 * MARGIN if self.key else 0), y1)
        self.camera = frame_points(framed, self.up, self.layout.aspect)
        self.set_camera(self.camera)
        self._caption = text_actor(self.plotter.renderer, self._font)
        self._caption.SetPosition(MARGIN, self.size[1] - MARGIN)
        self._caption_text = ""
        self.status: list[tuple[dict, bool]] = []

    def _joint_key(self) -> tuple[list, float]:
        """The key to the joint colours at the bottom of the side panel: (its lines, their
        height [px])."""
        out = []
        for text, color in JOINT_KEY:
            actor = text_actor(self.plotter.renderer, 14, color)
            actor.SetInput(text)
            out.append(actor)
        font = max(9, self.size[1] // 40)
        return out, stack(out, self.plotter.renderer, self.layout.panel_box, font, top=False)

    @property
    def aspect(self) -> float:
        """Width / height of the part of the image the scene is drawn in: a camera pose for
        :meth:`set_camera` is framed for this aspect (:func:`~nlpik.viz.camera.frame_points`)."""
        return self.layout.aspect

    def set_camera(self, pose: CameraPose) -> None:
        """Use camera ``pose`` (framed for :attr:`aspect`) from now on, drawn in the scene's part
        of the image: left of the side panel, below the caption's band."""
        self.camera = pose
        self.plotter.camera_position = [pose.position, pose.focal_point, pose.view_up]
        self.plotter.camera.view_angle = self.layout.view_angle(pose.view_angle)
        self.plotter.camera.SetWindowCenter(*self.layout.window_center())
        # A fixed clipping range around everything framed (a line goal runs one scene size
        # beyond it): no per-frame bounds computation, which costs a pipeline update.
        d = float(np.linalg.norm(np.subtract(pose.position, pose.focal_point)))
        reach = 3.0 * self.scene.size
        self.plotter.camera.clipping_range = (max(d - reach, 1e-3 * d), d + reach)

    def draw(self, q, goals=None, caption: str | None = None) -> None:
        """Pose the figure at ``q`` (dof,) and the goal markers (new targets: ``goals``)."""
        self.scene.update(q)
        text = caption or ""
        if text != self._caption_text:  # re-rasterised only when it changes
            self._caption.SetInput(text)
            self._caption_text = text
            w, h = self.layout.scene[0], self.layout.top or self.size[1] / 4
            fit(self._caption, self.plotter.renderer, w - 2 * MARGIN, h - MARGIN, self._font)
        self._caption.SetVisibility(bool(text))
        if self.markers is not None:
            self.status = self.markers.update(self.scene.q, goals)

    def render(self) -> None:
        """Render the current state into the window (off screen: into its buffer)."""
        # Plotter.render() does nothing before a first show or screenshot
        self.plotter.ren_win.Render()

    def image(self) -> np.ndarray:
        """The current view as (height, width, 3) uint8 RGB."""
        self.render()  # screenshot() alone may return the previous frame
        img = self.plotter.screenshot(return_img=True)
        return np.ascontiguousarray(img[..., :3])

    def frame(self, q, goals=None, caption: str | None = None) -> np.ndarray:
        """:meth:`draw` then :meth:`image`."""
        self.draw(q, goals, caption)
        return self.image()

    def close(self) -> None:
        """Release the render window."""
        self.plotter.close()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def render_image(
    figure: Figure,
    q=None,
    goals=None,
    size=(640, 480),
    caption: str | None = None,
    tolerances: dict | None = None,
    labels: bool = True,
    ground: bool = True,
) -> np.ndarray:
    """One RGB frame of ``figure`` at ``q`` (default: rest) with ``goals``.

    Returns (height, width, 3) uint8; see :class:`Renderer` for the arguments.
    """
    q = figure.rest if q is None else figure.check_q(q)
    with Renderer(
        figure, size, goals, poses=q, tolerances=tolerances, labels=labels, ground=ground
    ) as r:
        return r.frame(q, caption=caption)


def render_pair(
    figure: Figure,
    q_left,
    q_right,
    goals=None,
    size=REPORT_SIZE,
    captions: tuple[str, str] = ("start", "result"),
    tolerances: dict | None = None,
) -> np.ndarray:
    """Two panels side by side: ``figure`` at ``q_left`` and at ``q_right``, the same goals.

    Each panel is half of ``size``'s width (default :data:`REPORT_SIZE`); one camera frames both
    poses.  Returns
    (height, width, 3) uint8.
    """
    w, h = check_size(size)
    qs = np.stack([figure.check_q(q_left), figure.check_q(q_right)])
    halves = (w // 2, w - w // 2)
    panels = []
    for q, width, caption in zip(qs, halves, captions, strict=True):
        with Renderer(figure, (width, h), goals, poses=qs, tolerances=tolerances) as r:
            panels.append(r.frame(q, caption=caption))
    out = np.concatenate(panels, axis=1)
    out[:, halves[0] - 1 : halves[0] + 1] = 160  # a thin grey divider
    return out


def png_bytes(image: np.ndarray) -> bytes:
    """PNG file contents of an RGB image (through matplotlib, a core dependency)."""
    import matplotlib.image

    buf = io.BytesIO()
    matplotlib.image.imsave(buf, np.asarray(image, dtype=np.uint8), format="png")
    return buf.getvalue()


def save_png(image: np.ndarray, path: str | Path) -> Path:
    """Write ``image`` to ``path`` (a ``.png``); the folder is created if needed."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise VizError(f"{path}: images are written as .png; got {path.suffix or 'no suffix'!r}")
    data = png_bytes(image)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return path
