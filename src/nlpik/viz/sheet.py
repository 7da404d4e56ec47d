"""Contact sheets: chosen frames of a clip as one grid image, rendered off screen with pyvista.

Every tile is drawn as a frame of :func:`~nlpik.viz.video.write_video` is: one
:class:`~nlpik.viz.image.Renderer` whose camera frames every frame of the clip (so the figure
moves across the tiles as it moves in the video), the same view and trails, a caption per tile.
"""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np

from nlpik.figure.figure import Figure
from nlpik.kinematics import kinematics
from nlpik.viz.backend import VizError, check_size, pyvista
from nlpik.viz.camera import frame_points
from nlpik.viz.image import Renderer
from nlpik.viz.scene import figure_points

#: grey of the lines between tiles and of the empty tiles' edge
_DIVIDER = 160


@contextmanager
def clip_renderer(
    figure: Figure, q, size, goals=None, tolerances=None, view=None, trails=(), ground=True
):
    """A :class:`Renderer` for the frames ``q`` (N, dof): its camera frames all of them (from
    ``view`` = (azimuth, elevation) [deg] if given), the paths of the sites ``trails`` over all
    frames drawn as grey polylines, the ground grid unless ``ground`` is False."""
    w, h = size
    with Renderer(figure, (w, h), goals, poses=q, tolerances=tolerances, ground=ground) as r:
        if view is not None:
            r.set_camera(frame_points(figure_points(figure, q), r.up, r.aspect, *view))
        if trails:
            S, _ = kinematics(figure).sites(q)  # (N, S, 3)
            for site in trails:
                line = pyvista().lines_from_points(S[:, figure.site_index[site]])
                r.plotter.add_mesh(line, color="#7f7f7f", line_width=2)
        yield r


def check_frames(figure: Figure, frames) -> np.ndarray:
    """``frames`` as an (N, dof) float array of joint vectors of ``figure``, N >= 1, within its
    limits; else :class:`VizError` (one line)."""
    q = np.asarray(frames, dtype=float)
    if q.ndim != 2 or q.shape[1] != figure.dof or q.shape[0] < 1:
        raise VizError(
            f"frames must be an (N, {figure.dof}) array for figure {figure.name!r}; "
            f"got shape {q.shape}"
        )
    figure.check_q(q, "frames")
    return q


def sheet_picks(n_frames: int, n: int) -> np.ndarray:
    """``n`` frame indices spread evenly over ``n_frames`` frames, the first and the last
    included (every frame when there are no more than ``n``)."""
    if n < 1:
        raise VizError(f"a contact sheet needs at least 1 tile; got {n}")
    if n_frames <= n:
        return np.arange(n_frames)
    return np.unique(np.linspace(0, n_frames - 1, n).round().astype(int))


def contact_sheet(
    figure: Figure,
    frames,
    picks,
    tile=(400, 320),
    columns: int = 4,
    captions=None,
    view: tuple[float, float] | None = None,
    trails=(),
    ground: bool = True,
) -> np.ndarray:
    """The frames ``picks`` of ``frames`` (N, dof) as a grid of ``columns`` tiles per row.

    Args:
        figure: the figure.
        frames: (N, dof) joint vectors, the whole clip (the camera frames every one).
        picks: indices of the frames to draw, in order (left to right, then down).
        tile: (width, height) [px] of one tile.
        columns: tiles per row (fewer when there are fewer picks).
        captions: None or one string per pick, at the top left of its tile.
        view: (azimuth, elevation) [deg] as in :func:`~nlpik.viz.video.write_video`.
        trails: site names whose paths over all frames are drawn in every tile.
        ground: draw the ground grid.

    Returns:
        (rows × tile height, columns × tile width, 3) uint8; empty cells of the last row white.
        Raises :class:`VizError` (one line) for bad frames, picks, captions, sizes or sites.
    """
    tw, th = check_size(tile)
    q = check_frames(figure, frames)
    picks = np.asarray(picks)
    if picks.ndim != 1 or len(picks) == 0 or picks.dtype.kind not in "iu":
        raise VizError(f"picks must be a non-empty list of frame indices; got {picks!r}")
    if picks.min() < 0 or picks.max() >= len(q):
        raise VizError(f"picks must be frame indices in 0..{len(q) - 1}; got {picks.tolist()}")
    if not (isinstance(columns, int) and columns >= 1):
        raise VizError(f"columns must be a positive integer; got {columns!r}")
    if captions is not None and (isinstance(captions, str) or len(captions) != len(picks)):
        raise VizError(f"captions must be a list of {len(picks)} strings (one per pick)")
    for site in trails:
        figure.site(site)  # an unknown site: the error lists the valid ones
    cols = min(columns, len(picks))
    rows = -(-len(picks) // cols)
    out = np.full((rows * th, cols * tw, 3), 255, np.uint8)
    with clip_renderer(figure, q, (tw, th), view=view, trails=trails, ground=ground) as r:
        for k, i in enumerate(picks):
            y, x = (k // cols) * th, (k % cols) * tw
            out[y : y + th, x : x + tw] = r.frame(
                q[i], caption=captions[k] if captions is not None else None
            )
    for c in range(1, cols):  # thin grey lines between the tiles
        out[:, c * tw - 1 : c * tw + 1] = _DIVIDER
    for c in range(1, rows):
        out[c * th - 1 : c * th + 1] = _DIVIDER
    return out
