"""The ``nlpik drag`` window: a view of a :class:`~nlpik.viz.drag.DragSession`.

:class:`DragView` holds the plain callbacks — a handle moved, a key pressed — each of which
only changes the session (a goal's target, hard/soft, the back end) and redraws its state; they
work the same on an off-screen renderer, which is how they are tested and benchmarked.
:func:`run_drag_window` wires them to pyvista sphere widgets and key events on a display.

Keys: ``1``–``9`` select a goal, ``h`` makes the selected goal hard or soft, ``n`` switches to
the next back end, ``r`` resets pose and goals, ``k`` keeps (saves) the pose, ``q`` quits.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from nlpik.viz.backend import VizError, has_display
from nlpik.viz.drag import DragSession
from nlpik.viz.image import Renderer

KEYS = {
    "h": "hard/soft for the selected goal",
    "n": "next back end",
    "r": "reset pose and goals",
    "k": "keep: save the pose",
    "1-9": "select a goal",
    "q": "quit",
}


class DragView:
    """Callbacks between a session and a renderer.

    Args:
        session: the state.
        renderer: a :class:`~nlpik.viz.image.Renderer` built with the session's goals.
        save_path: where ``k`` saves the pose (.toml or .json).
    """

    def __init__(
        self, session: DragSession, renderer: Renderer, save_path: str | Path = "pose.toml"
    ) -> None:
        self.session, self.renderer = session, renderer
        self.save_path = Path(save_path)
        self.selected = session.handles()[0][0] if session.handles() else 0
        self.widgets: dict[int, object] = {}  # goal index -> sphere widget (window only)

    def redraw(self, render: bool = True) -> None:
        """Draw the session's pose and goals; ``render`` pushes the frame to the window."""
        s = self.session
        self.renderer.draw(
            s.q, s.pairs, caption=s.status_text() + f"\nselected: goal {self.selected + 1}"
        )
        if render:
            self.renderer.render()

    def on_handle(self, point, index: int, render: bool = True):
        """Goal ``index``'s handle moved to ``point`` [m]: re-solve and redraw."""
        self.selected = int(index)
        result = self.session.move_handle(index, np.asarray(point, dtype=float))
        self.redraw(render)
        return result

    def on_key(self, key: str, render: bool = True) -> str:
        """Handle one key (see :data:`KEYS`); returns the session's message."""
        s = self.session
        if key.isdigit() and 1 <= int(key) <= len(s.pairs):
            self.selected = int(key) - 1
            s.message = f"selected goal {key}: {s.pairs[self.selected][0].name}"
        elif key == "h":
            s.toggle_hard(self.selected)
            s.resolve()
        elif key == "n":
            s.next_solver()
            s.resolve()
        elif key == "r":
            s.reset()
            points = dict(s.handles())
            for i, w in self.widgets.items():
                w.SetCenter(*points[i])
        elif key == "k":
            s.save_pose(self.save_path)
        else:
            return s.message
        self.redraw(render)
        return s.message


def run_drag_window(
    session: DragSession, size=(800, 600), save_path: str | Path = "pose.toml"
) -> None:
    """Open the interactive window (blocks until it is closed); needs a display."""
    if not has_display():
        raise VizError(
            "nlpik drag needs a display (DISPLAY/WAYLAND_DISPLAY is not set); "
            "use 'nlpik render' for pictures without one"
        )
    # speed over smooth edges
    renderer = Renderer(
        session.figure,
        size,
        session.pairs,
        poses=session.q,
        off_screen=False,
        tolerances=session.tolerances,
        anti_aliasing=False,
    )
    view = DragView(session, renderer, save_path)
    pl = renderer.plotter
    handles = session.handles()
    if handles:
        indices = [i for i, _ in handles]
        widgets = pl.add_sphere_widget(
            lambda point, k: view.on_handle(point, indices[k]),
            center=np.array([h for _, h in handles]),
            radius=1.2 * renderer.markers.r,
            color="orange",
            selected_color="yellow",
            test_callback=False,
            interaction_event="always",
        )
        widgets = widgets if isinstance(widgets, list) else [widgets]
        view.widgets = dict(zip(indices, widgets, strict=True))
    for key in ("h", "n", "r", "k", *map(str, range(1, 10))):
        pl.add_key_event(key, lambda k=key: view.on_key(k))
    view.redraw(render=False)
    pl.show(title=f"nlpik drag: {session.figure.name}")
