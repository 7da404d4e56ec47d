"""Goals drawn as their kinds describe them, green when met and magenta when missed.

Each goal kind says what to draw in its own module (:meth:`nlpik.goals.base.Goal.marker`: flat
shapes in world coordinates and a label anchor, see :mod:`nlpik.goals.marker`); this module turns
those shapes into pyvista meshes once and moves their points at every pose, so a new goal kind is
drawn without a change here.  Markers are drawn unlit in flat colours, so they stand apart from
the shaded figure.  "Met" means every error measure of the goal is within its tolerance (the
given ``tolerances`` over :data:`nlpik.measures.DEFAULT_TOLERANCES`), judged on FK at the drawn
pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nlpik.errors import GoalError
from nlpik.goals.base import Goal
from nlpik.goals.frame_values import FrameValues
from nlpik.goals.marker import Marker, MarkerView, Shape
from nlpik.measures import DEFAULT_TOLERANCES
from nlpik.viz.backend import pyvista
from nlpik.viz.overlay import Layout, stack, text_actor

MET_COLOR = (0.05, 0.75, 0.30)
_TEXT_MET = (0.0, 0.50, 0.20)  # the legend's text: the marker colours, darker to read
MISSED_COLOR = (0.90, 0.10, 0.70)
GAZE_COLOR = (0.35, 0.35, 0.35)
_TEXT_MISSED = (0.70, 0.0, 0.52)


def goal_pairs(goals) -> list[tuple[Goal, bool]]:
    """``goals`` as (goal, hard) pairs: accepts goals or pairs (as ``Problem.goals_at`` gives)."""
    out = []
    for i, g in enumerate(goals or ()):
        pair = (g, False) if isinstance(g, Goal) else tuple(g)
        if len(pair) != 2 or not isinstance(pair[0], Goal):
            raise GoalError(f"goal {i}: expected a Goal or a (Goal, hard) pair; got {g!r}")
        out.append((pair[0], bool(pair[1])))
    return out


def is_met(errors: dict[str, float], tolerances: dict[str, float] | None = None) -> bool:
    """Every measure within its tolerance (a goal without measures, posture, counts as met)."""
    tol = {**DEFAULT_TOLERANCES, **(tolerances or {})}
    return all(v <= tol.get(k, math.inf) for k, v in errors.items())


def handle_point(goal: Goal) -> np.ndarray | None:
    """The point a user drags to move ``goal`` [m], or None (:meth:`Goal.handle`)."""
    return goal.handle()


def with_handle(goal: Goal, point) -> Goal:
    """A copy of ``goal`` moved rigidly so that :func:`handle_point` is at ``point``."""
    old = goal.handle()
    if old is None:
        raise GoalError(f"{goal.name}: a {goal.kind} goal has no point to move")
    return goal.moved(np.asarray(point, dtype=float).reshape(3) - old)


@dataclass
class _Part:
    mesh: object
    actor: object
    shape: Shape  # the shape last drawn: its kind, point count and faces


class GoalMarkers:
    """The markers of ``goals`` in ``plotter``; :meth:`update` re-places and re-colours them.

    What each goal shows comes from its kind (:meth:`Goal.marker`); the meshes are built the
    first time a shape's tag appears and moved (their points overwritten) afterwards.

    Args:
        plotter: a ``pyvista.Plotter``.
        figure: the figure whose sites the goals name.
        goals: goals or (goal, hard) pairs.
        size: the scene's size [m] (sets marker radii and lengths).
        tolerances: success tolerances per error measure.
        labels: write each goal's errors in a legend (in :attr:`area`, the side panel's top
            by default).
    """

    def __init__(
        self,
        plotter,
        figure,
        goals,
        size: float,
        tolerances: dict | None = None,
        labels: bool = True,
    ) -> None:
        self.plotter, self.figure = plotter, figure
        self.pairs = goal_pairs(goals)
        self.size, self.tolerances, self.labels = float(size), tolerances, labels
        self._sphere = pyvista().Sphere(radius=1.0, theta_resolution=16, phi_resolution=12)
        self.parts: list[dict[str, _Part]] = [{} for _ in self.pairs]
        self.texts = [self._text() for _ in self.pairs] if labels else []
        #: (x0, x1, y0, y1) [px] the legend stays in (set by the Renderer to its side panel)
        self.area = Layout.of(plotter.window_size, True, False, 0).panel_box
        self.header = self._text() if labels else None
        if self.header is not None:
            self.header.SetInput("goals: green met,\nmagenta missed")
            self.header.GetTextProperty().SetColor(0.25, 0.25, 0.25)
        self._colors: list[tuple] = [MET_COLOR] * len(self.pairs)
        self.status: list[tuple[dict, bool]] = []

    # ---- building ----------------------------------------------------------------------------
    def _polydata(self, shape: Shape):
        pv = pyvista()
        if shape.kind == "sphere":
            mesh = self._sphere.copy()
            mesh.points = shape.points + shape.radius * np.asarray(self._sphere.points)
            return mesh
        pts = np.ascontiguousarray(shape.points, dtype=float)
        if shape.kind == "lines":
            return pv.PolyData(pts, lines=_segments(len(pts) // 2))
        if shape.kind == "surface":
            return pv.PolyData(pts, faces=np.asarray(shape.faces))
        raise GoalError(f"marker shape {shape.tag!r}: unknown kind {shape.kind!r}")

    def _add(self, name: str, shape: Shape, color) -> _Part:
        mesh = self._polydata(shape)
        kw = {"lighting": False, "opacity": shape.opacity}
        if shape.kind == "lines" or shape.wireframe:
            kw["line_width"] = shape.width
        if shape.wireframe:
            kw["style"] = "wireframe"
        actor = self.plotter.add_mesh(
            mesh, name=name, color=color if shape.status else GAZE_COLOR, **kw
        )
        return _Part(mesh, actor, shape)

    def _draw(self, i: int, marker: Marker) -> None:
        """Build or move goal ``i``'s meshes to ``marker``'s shapes; hide the ones it omits."""
        parts = self.parts[i]
        for shape in marker.shapes:
            part = parts.get(shape.tag)
            if part is None:
                parts[shape.tag] = self._add(f"goal{i}-{shape.tag}", shape, self._colors[i])
                continue
            if _same_layout(part.shape, shape):
                if shape.kind == "sphere":
                    pts = shape.points + shape.radius * np.asarray(self._sphere.points)
                else:
                    pts = np.ascontiguousarray(shape.points, dtype=float)
                part.mesh.points = pts
            else:
                part.mesh.copy_from(self._polydata(shape))
            part.shape = shape
            part.actor.SetVisibility(True)
        drawn = {shape.tag for shape in marker.shapes}
        for tag, part in parts.items():
            if tag not in drawn:
                part.actor.SetVisibility(False)

    def _text(self):
        """A legend entry (in :attr:`area`, in pixels; placed by :meth:`_layout`)."""
        return text_actor(self.plotter.renderer, self._font())

    def _font(self) -> int:
        return max(10, int(self.plotter.window_size[1] / 36))

    def _layout(self) -> None:
        """Stack the visible legend entries from the top of :attr:`area`, the font shrunk until
        every line fits its width and all of them its height."""
        shown = [t for t in self.texts if t.GetVisibility()]
        self.header.SetVisibility(bool(shown))
        if shown:
            stack([self.header, *shown], self.plotter.renderer, self.area, self._font())

    # ---- posing ------------------------------------------------------------------------------
    def update(self, q, goals=None) -> list[tuple[dict, bool]]:
        """Place the markers for joint vector ``q``; returns (errors, met) per goal.

        ``goals``, if given, are new targets of the same kinds in the same order.
        """
        from nlpik.kinematics.fk import kinematics

        if goals is not None:
            pairs = goal_pairs(goals)
            if [g.kind for g, _ in pairs] != [g.kind for g, _ in self.pairs]:
                raise GoalError("GoalMarkers.update: the goals must keep their kinds and order")
            self.pairs = pairs
        q = self.figure.check_q(q)
        SP, SR = kinematics(self.figure).sites(q)
        view = MarkerView(self.figure, q, np.asarray(SR), np.asarray(SP), self.size)
        frames = FrameValues(self.figure, q, view.site_R, view.site_p)
        self.status = []
        for i, (goal, hard) in enumerate(self.pairs):
            errors = goal.errors_in(frames)
            met = is_met(errors, self.tolerances)
            self.status.append((errors, met))
            marker = goal.marker(view)
            color = MET_COLOR if met else MISSED_COLOR
            if self._colors[i] != color:  # pyvista's colour setter is slow: set on change
                self._colors[i] = color
                for part in self.parts[i].values():
                    if part.shape.status:
                        part.actor.GetProperty().SetColor(*color)
            self._draw(i, marker)
            if self.texts:
                text = self.texts[i]
                label = f"{goal.name}:\n  {goal.marker_label(errors, hard)}"
                if text.GetInput() != label:  # re-rasterised only when it changes
                    text.SetInput(label)
                    text.GetTextProperty().SetColor(*(_TEXT_MET if met else _TEXT_MISSED))
                text.SetVisibility(bool(errors))
        if self.texts:
            self._layout()
        return self.status


def _same_layout(old: Shape, new: Shape) -> bool:
    """Whether ``new`` only moves ``old``'s points (same kind, count and faces)."""
    if old.kind != new.kind or np.shape(old.points) != np.shape(new.points):
        return False
    if old.kind == "surface":
        return np.array_equal(old.faces, new.faces)
    return True


def _segments(n: int) -> np.ndarray:
    return np.concatenate([[2, 2 * i, 2 * i + 1] for i in range(n)])
