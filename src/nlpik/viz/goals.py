"""Goals drawn as what they are, green when met and magenta when missed, the error beside.

* position: a sphere at the target and a line from the site to it;
* orientation: the goal's axes as a triad at the site (x longest, then y, then z);
* pose: the target sphere and the goal triad at the target;
* aim: the target sphere, the ray from the site to it, and the site's current aim axis (grey);
* line: the line (a long segment) with a dot at its point, and the site's offset from it;
* plane / halfspace: a square of the plane around the site's foot point (a half-space adds an
  arrow along the normal, pointing to the forbidden side), a dot at the plane's point;
* box: its edges and a faint fill;
* posture: nothing in 3D (it is a preference, not a place).

Markers are drawn unlit in flat colours, so they stand apart from the shaded figure.  "Met"
means every error measure of the goal is within its tolerance
(:data:`nlpik.measures.DEFAULT_TOLERANCES` unless given), judged on FK at the drawn pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nlpik.errors import GoalError
from nlpik.goals.base import Goal
from nlpik.goals.orientation import goal_matrix
from nlpik.measures import DEFAULT_TOLERANCES
from nlpik.viz.backend import pyvista

MET_COLOR = (0.05, 0.75, 0.30)
MISSED_COLOR = (0.90, 0.10, 0.70)
GAZE_COLOR = (0.35, 0.35, 0.35)


def goal_pairs(goals) -> list[tuple[Goal, bool]]:
    """``goals`` as (goal, hard) pairs: accepts goals or pairs (as ``Problem.goals_at`` gives)."""
    out = []
    for i, g in enumerate(goals or ()):
        pair = (g, False) if isinstance(g, Goal) else tuple(g)
        if len(pair) != 2 or not isinstance(pair[0], Goal):
            raise GoalError(f"goal {i}: expected a Goal or a (Goal, hard) pair; got {g!r}")
        out.append((pair[0], bool(pair[1])))
    return out


def format_errors(errors: dict[str, float]) -> str:
    """``"pos 2.3 mm, rot 1.2°"``: a goal's errors in readable units."""
    parts = []
    for key, v in errors.items():
        if key in ("position", "distance"):
            mm = v * 1e3
            parts.append(
                f"{'pos' if key == 'position' else 'dist'} "
                + (f"{v:.3g} m" if mm >= 1e3 else f"{mm:.3g} mm" if mm >= 1e-3 else "< 0.001 mm")
            )
        else:
            deg = math.degrees(v)
            parts.append(
                f"{'rot' if key == 'orientation' else 'aim'} "
                + (f"{deg:.3g}°" if deg >= 1e-3 else "< 0.001°")
            )
    return ", ".join(parts)


def is_met(errors: dict[str, float], tolerances: dict[str, float] | None = None) -> bool:
    """Every measure within its tolerance (a goal without measures, posture, counts as met)."""
    tol = {**DEFAULT_TOLERANCES, **(tolerances or {})}
    return all(v <= tol.get(k, math.inf) for k, v in errors.items())


def handle_point(goal: Goal) -> np.ndarray | None:
    """The point a user drags to move ``goal`` [m], or None (orientation, posture)."""
    if goal.kind in ("position", "pose", "aim"):
        return np.asarray(goal.target, dtype=float)
    if goal.kind in ("line", "plane", "halfspace"):
        return np.asarray(goal.point, dtype=float)
    if goal.kind == "box":
        return (np.asarray(goal.lower) + np.asarray(goal.upper)) / 2
    return None


def with_handle(goal: Goal, point) -> Goal:
    """A copy of ``goal`` moved rigidly so that :func:`handle_point` is at ``point``."""
    old = handle_point(goal)
    if old is None:
        raise GoalError(f"{goal.name}: a {goal.kind} goal has no point to move")
    v = goal.values().copy()
    shift = np.asarray(point, dtype=float).reshape(3) - old
    v[0:3] += shift
    if goal.kind == "box":
        v[3:6] += shift
    return goal.with_values(v)


@dataclass
class _Part:
    mesh: object
    actor: object
    kind: str  # sphere | lines | quad | box
    status_colored: bool = True


class GoalMarkers:
    """The markers of ``goals`` in ``plotter``; :meth:`update` re-places and re-colours them.

    Args:
        plotter: a ``pyvista.Plotter``.
        figure: the figure whose sites the goals name.
        goals: goals or (goal, hard) pairs.
        size: the scene's size [m] (sets marker radii and lengths).
        tolerances: success tolerances per error measure.
        labels: write each goal's errors beside it.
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
        self.r = 0.022 * self.size
        self._sphere = np.asarray(
            pyvista().Sphere(radius=1.0, theta_resolution=16, phi_resolution=12).points
        )
        # markers are posed by overwriting points: every sphere part starts as this template
        self.parts: list[list[_Part]] = [self._make(i, g) for i, (g, _) in enumerate(self.pairs)]
        self.texts = [self._text() for _ in self.pairs] if labels else []
        self._colors: list[tuple | None] = [None] * len(self.pairs)
        self.status: list[tuple[dict, bool]] = []

    # ---- building ----------------------------------------------------------------------------
    def _add(self, name: str, kind: str, mesh, status: bool = True, **kw) -> _Part:
        kw.setdefault("lighting", False)
        actor = self.plotter.add_mesh(
            mesh, name=name, color=MET_COLOR if status else GAZE_COLOR, **kw
        )
        return _Part(mesh, actor, kind, status)

    def _make(self, i: int, goal: Goal) -> list[_Part]:
        pv = pyvista()
        sph = pv.Sphere(radius=1.0, theta_resolution=16, phi_resolution=12)
        sphere = lambda tag: self._add(f"goal{i}-{tag}", "sphere", sph.copy(), True)  # noqa: E731
        lines = lambda tag, n, status=True, width=3: self._add(  # noqa: E731
            f"goal{i}-{tag}",
            "lines",
            pv.PolyData(np.zeros((2 * n, 3)), lines=_segments(n)),
            status,
            line_width=width,
        )
        k = goal.kind
        if k == "position":
            return [sphere("target"), lines("error", 1)]
        if k == "orientation":
            return [lines("triad", 3, width=4)]
        if k == "pose":
            return [sphere("target"), lines("triad", 3, width=4), lines("error", 1)]
        if k == "aim":
            return [sphere("target"), lines("ray", 1), lines("gaze", 1, status=False, width=2)]
        if k == "line":
            return [sphere("point"), lines("line", 1), lines("error", 1, width=2)]
        if k in ("plane", "halfspace"):
            quad = pv.PolyData(np.zeros((4, 3)), faces=[4, 0, 1, 2, 3])
            parts = [
                sphere("point"),
                self._add(f"goal{i}-plane", "quad", quad, True, opacity=0.35),
                lines("error", 1, width=2),
            ]
            if k == "halfspace":
                parts.append(lines("normal", 1, width=4))
            return parts
        if k == "box":
            box = pv.PolyData(np.zeros((8, 3)), faces=_BOX_FACES)
            return [
                self._add(f"goal{i}-edges", "box", box, True, style="wireframe", line_width=3),
                self._add(f"goal{i}-fill", "box", box.copy(), True, opacity=0.12),
                lines("error", 1, width=2),
            ]
        return []  # posture

    def _text(self):
        """A 2D text overlay anchored at a world point (cheaper to draw than a 3D billboard)."""
        from vtkmodules.vtkRenderingCore import vtkTextActor

        actor = vtkTextActor()
        actor.GetPositionCoordinate().SetCoordinateSystemToWorld()
        prop = actor.GetTextProperty()
        prop.SetFontSize(max(10, int(self.plotter.window_size[1] / 36)))
        prop.SetColor(0.1, 0.1, 0.1)
        prop.SetJustificationToLeft()
        prop.SetVerticalJustificationToCentered()
        self.plotter.renderer.AddViewProp(actor)
        return actor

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
        right = self._screen_right()
        self.status = []
        for i, (goal, hard) in enumerate(self.pairs):
            site = getattr(goal, "site", None)
            if site is None:
                R = p = None
            else:
                j = self.figure.site_index[site]
                R, p = SR[j], SP[j]
            errors = goal.errors(R, p, q)
            met = is_met(errors, self.tolerances)
            self.status.append((errors, met))
            anchor = self._place(goal, self.parts[i], R, p)
            color = MET_COLOR if met else MISSED_COLOR
            if self._colors[i] != color:  # pyvista's colour setter is slow: set on change
                self._colors[i] = color
                for part in self.parts[i]:
                    if part.status_colored:
                        part.actor.GetProperty().SetColor(*color)
            if self.texts:
                text = self.texts[i]
                label = ("hard " if hard else "") + (format_errors(errors) or goal.kind)
                if text.GetInput() != label:  # re-rasterised only when it changes
                    text.SetInput(label)
                text.SetVisibility(anchor is not None and bool(errors))
                if anchor is not None:
                    text.GetPositionCoordinate().SetValue(*(anchor + 2.5 * self.r * right))
        return self.status

    def _screen_right(self) -> np.ndarray:
        cam = self.plotter.camera
        d = np.asarray(cam.focal_point) - np.asarray(cam.position)
        right = np.cross(d, np.asarray(cam.up))
        n = np.linalg.norm(right)
        return right / n if n > 0 else np.array([1.0, 0.0, 0.0])

    def _place(self, goal: Goal, parts: list[_Part], R, p) -> np.ndarray | None:
        """Set the parts' points; return where the label goes."""
        k, r, L = goal.kind, self.r, self.size
        if k == "position":
            t = np.asarray(goal.target)
            _set(parts[0], t + r * self._sphere)
            _set(parts[1], np.stack([p, t]))
            return t
        if k in ("orientation", "pose"):
            Rg = goal_matrix(goal.x_axis, goal.y_axis)
            origin = p if k == "orientation" else np.asarray(goal.target)
            lengths = np.array([0.16, 0.12, 0.08]) * L
            tri = np.stack([np.repeat(origin[None], 3, 0), origin + (Rg * lengths).T], axis=1)
            if k == "pose":
                _set(parts[0], origin + r * self._sphere)
                _set(parts[2], np.stack([p, origin]))
            _set(parts[1 if k == "pose" else 0], tri.reshape(-1, 3))
            return origin
        if k == "aim":
            t = np.asarray(goal.target)
            _set(parts[0], t + r * self._sphere)
            _set(parts[1], np.stack([p, t]))
            a = R @ np.asarray(goal.axis)
            _set(parts[2], np.stack([p, p + np.linalg.norm(t - p) * a]))
            return t
        if k == "line":
            a, u = np.asarray(goal.point), np.asarray(goal.direction)
            _set(parts[0], a + 0.6 * r * self._sphere)
            foot = a + u * (u @ (p - a))
            _set(parts[1], np.stack([foot - L * u, foot + L * u]))
            _set(parts[2], np.stack([p, foot]))
            return foot
        if k in ("plane", "halfspace"):
            a, n = np.asarray(goal.point), np.asarray(goal.normal)
            foot = p - n * (n @ (p - a))
            e1, e2 = _perp(n)
            h = 0.25 * L
            _set(parts[0], a + 0.6 * r * self._sphere)
            _set(
                parts[1],
                np.stack(
                    [
                        foot + h * (s1 * e1 + s2 * e2)
                        for s1, s2 in ((-1, -1), (1, -1), (1, 1), (-1, 1))
                    ]
                ),
            )
            _set(parts[2], np.stack([p, foot]))
            if k == "halfspace":
                _set(parts[3], np.stack([foot, foot + 0.12 * L * n]))
            return foot
        if k == "box":
            lo, hi = np.asarray(goal.lower), np.asarray(goal.upper)
            corners = np.array(
                [
                    [(lo, hi)[b >> 0 & 1][0], (lo, hi)[b >> 1 & 1][1], (lo, hi)[b >> 2 & 1][2]]
                    for b in range(8)
                ]
            )
            _set(parts[0], corners)
            _set(parts[1], corners)
            _set(parts[2], np.stack([p, np.clip(p, lo, hi)]))
            return hi
        return None


# Box corners are numbered by bits (x, y, z) = (b & 1, b >> 1 & 1, b >> 2 & 1).
_BOX_FACES = np.array(
    [4, 0, 1, 3, 2, 4, 4, 5, 7, 6, 4, 0, 1, 5, 4, 4, 2, 3, 7, 6, 4, 0, 2, 6, 4, 4, 1, 3, 7, 5]
)


def _segments(n: int) -> np.ndarray:
    return np.concatenate([[2, 2 * i, 2 * i + 1] for i in range(n)])


def _set(part: _Part, points: np.ndarray) -> None:
    part.mesh.points = np.ascontiguousarray(points, dtype=float)


def _perp(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors perpendicular to the unit vector n and to each other."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)
