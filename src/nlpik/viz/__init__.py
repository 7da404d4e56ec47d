"""Pictures of figures and goals with pyvista, off screen by default; videos through imageio.

``render_image`` gives one RGB frame of a figure at a pose with its goals; ``write_video`` a
clip of joint vectors (MP4 or GIF), ``contact_sheet`` chosen frames of one as a grid image;
``write_solve_video`` a solve's iterates beside its
objective curve; :class:`DragSession` is the state behind ``nlpik drag``.  Names are imported on
first use, so ``import nlpik.viz`` does not load VTK.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "VizError": "nlpik.viz.backend",
    "rendering_problem": "nlpik.viz.backend",
    "up_axis": "nlpik.viz.camera",
    "frame_points": "nlpik.viz.camera",
    "FigureScene": "nlpik.viz.scene",
    "GoalMarkers": "nlpik.viz.goals",
    "Renderer": "nlpik.viz.image",
    "render_image": "nlpik.viz.image",
    "render_pair": "nlpik.viz.image",
    "save_png": "nlpik.viz.image",
    "write_video": "nlpik.viz.video",
    "write_solve_video": "nlpik.viz.video",
    "contact_sheet": "nlpik.viz.sheet",
    "DragSession": "nlpik.viz.drag",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'nlpik.viz' has no attribute {name!r}")
