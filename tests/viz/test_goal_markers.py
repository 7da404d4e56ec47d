"""Goal markers come from the goal kinds themselves (``Goal.marker``): a kind defined outside
nlpik is drawn by the renderer unchanged, every built-in kind keeps its shapes from pose to pose,
and describing markers needs no renderer.
"""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import dataclass

import numpy as np
from viz_helpers import SIZE, project

from nlpik.figure import builtin_figure
from nlpik.goals import GOAL_KINDS, Goal
from nlpik.goals.marker import Marker, MarkerView, polygon, sphere
from nlpik.kinematics import kinematics
from nlpik.viz.goals import MET_COLOR, MISSED_COLOR
from nlpik.viz.image import Renderer


@dataclass(frozen=True)
class RingGoal(Goal):
    """A kind that nlpik's renderer has never heard of: the site within ``radius`` of ``centre``,
    drawn as a polygon whose corner count grows with the error (so its layout changes)."""

    site: str
    centre: tuple[float, float, float]
    radius: float = 0.05
    weight: float = 1.0

    kind = "ring"
    value_fields = (("centre", 3),)

    def residual(self, ctx, v):  # pragma: no cover - never solved here
        raise NotImplementedError

    def errors(self, R, p, q):
        return {"distance": max(0.0, math.dist(self.centre, p) - self.radius)}

    def marker(self, view):
        _, p = view.frame(self.site)
        c = np.asarray(self.centre)
        n = 6 if self.errors(None, p, view.q)["distance"] > 0 else 12
        t = np.linspace(0, 2 * np.pi, n, endpoint=False)
        ring = c + self.radius * np.stack([np.cos(t), np.sin(t), 0 * t], axis=1)
        return Marker((sphere("centre", c, view.radius), polygon("ring", ring, 1.0)), c)


def _pixels(img, colour, tol=12):
    return np.all(np.abs(img.astype(int) - np.array(colour) * 255) <= tol, axis=-1)


def test_a_kind_defined_outside_nlpik_is_drawn_where_it_projects_in_its_state():
    fig = builtin_figure("chain-7")
    P, _ = kinematics(fig).sites(fig.rest)
    tip = P[fig.site_index["tip"]]
    far, near = RingGoal("tip", (0.3, 0.5, 0.3), 0.1), RingGoal("tip", tuple(tip), 0.1)
    with Renderer(fig, size=(2 * SIZE[0], 2 * SIZE[1]), goals=[far], labels=False) as r:
        img = r.frame(fig.rest)
        col, row = project(r, [far.centre])[0].round().astype(int)
        assert _pixels(img, MISSED_COLOR)[row - 2 : row + 3, col - 2 : col + 3].any()
        assert not _pixels(img, MET_COLOR).any()
        ring = r.markers.parts[0]["ring"]
        assert ring.mesh.n_points == 6
        # the same renderer, the goal moved onto the tip: met, and its ring re-built with 12 corners
        img = r.frame(fig.rest, goals=[near])
        assert ring.mesh.n_points == 12 and list(ring.mesh.faces) == [12, *range(12)]
        assert _pixels(img, MET_COLOR).sum() >= 3 and not _pixels(img, MISSED_COLOR).any()


def test_every_built_in_kind_keeps_its_shape_tags_and_layout_from_pose_to_pose():
    from nlpik.goals.targets import random_reachable_goals

    fig = builtin_figure("chain-7")
    kin = kinematics(fig)
    rng = np.random.default_rng(3)
    seen = set()
    for kind in GOAL_KINDS:
        goal = random_reachable_goals(fig, [{"kind": kind, "site": "tip"}], rng)[0][0]
        shapes = []
        for q in (fig.rest, fig.rest + 0.3):
            P, R = kin.sites(q)
            marker = goal.marker(MarkerView(fig, q, np.asarray(R), np.asarray(P), 1.0))
            shapes.append([(s.tag, s.kind, np.shape(s.points)) for s in marker.shapes])
            for s in marker.shapes:
                assert np.all(np.isfinite(s.points)), f"{kind}: {s.tag} has non-finite points"
        assert shapes[0] == shapes[1], f"{kind}: shapes change with the pose"
        seen.add(kind) if shapes[0] else None
    assert seen == set(GOAL_KINDS) - {"posture"}


def test_markers_are_described_without_loading_a_renderer():
    code = (
        "import sys, numpy as np\n"
        "from nlpik.figure import builtin_figure\n"
        "from nlpik.goals import GOAL_KINDS\n"
        "from nlpik.goals.targets import random_reachable_goals\n"
        "from nlpik.goals.marker import MarkerView\n"
        "from nlpik.kinematics import kinematics\n"
        "fig = builtin_figure('chain-7'); P, R = kinematics(fig).sites(fig.rest)\n"
        "rng = np.random.default_rng(0)\n"
        "for k in GOAL_KINDS:\n"
        "    g = random_reachable_goals(fig, [{'kind': k, 'site': 'tip'}], rng)[0][0]\n"
        "    g.marker(MarkerView(fig, fig.rest, np.asarray(R), np.asarray(P), 1.0))\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in ('pyvista', 'vtk', 'vtkmodules')]\n"
        "print(bad)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
