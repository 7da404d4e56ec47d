"""Collision goal: every pair of capsules, and every capsule and obstacle, at least d_min apart.

The pairs are the figure's self-collision pairs (:func:`~nlpik.collision.pairs.self_pairs`: all
but same-body and parent–child, less ``exclude``; or the explicit ``pairs``) and each moving
capsule against each world obstacle (:mod:`nlpik.collision.obstacles`).  Each pair's distance
dₖ(θ) is exact (:mod:`nlpik.collision.distance`), so the constraint means what it says:

* hard: one row per pair, dₖ − d_min ≥ −tol — a constraint per pair rather than one aggregate,
  because a pair's row is as smooth as its distance and IPOPT and SQP see which pair is active;
* soft: rₖ = max(0, d_min − dₖ), a C¹ potential that is zero while the pair keeps its distance,
  so pairs beyond d_min cost nothing and pairs come and go smoothly (Drake's minimum-distance
  penalty with the influence distance at d_min).

Its measure ``penetration`` [m] is max(0, d_min − minₖ dₖ): how far the closest pair is inside
its distance.  d_min and the obstacles' numbers are NLP parameters (moved without a rebuild).
Its marker draws the capsules it checks, the obstacles, and the closest pair's gap.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from nlpik.collision.distance import capsule_capsule
from nlpik.collision.mesh import capsule_mesh
from nlpik.collision.obstacles import Obstacle, obstacle_from_inline
from nlpik.collision.ops import CASADI, NUMPY
from nlpik.collision.pairs import self_pairs
from nlpik.errors import GoalError
from nlpik.goals import verdict
from nlpik.goals.base import Goal, check_weight, inline_numbers
from nlpik.goals.frame_values import FrameValues, frames_at
from nlpik.goals.marker import BOX_FACES, Marker, Shape, box_corners, polygon, segments
from nlpik.goals.registry import register_goal
from nlpik.spatial.quaternion import quat_to_matrix


@register_goal
@dataclass(frozen=True)
class CollisionGoal(Goal):
    """Keep the figure's capsules ``d_min`` [m] apart from each other (``self_collision``) and
    from the ``obstacles``."""

    d_min: float = 0.0
    obstacles: tuple[Obstacle, ...] = ()
    self_collision: bool = True
    exclude: tuple = ()
    pairs: tuple[tuple[str, str], ...] | None = None
    weight: float = 1.0

    template_keys = {
        "d_min": "number",
        "self_collision": "bool",
        "exclude": "any",
        "pairs": "any",
        "obstacles": "any",
    }
    kind = "collision"
    inline = "collision[:d_min] (obstacles: --obstacle)"

    def __post_init__(self) -> None:
        d = np.asarray(self.d_min, dtype=float).reshape(-1)
        if d.size != 1 or not np.isfinite(d[0]):
            raise GoalError(
                f"collision goal: d_min must be a finite number [m]; got {self.d_min!r}"
            )
        obstacles = tuple(
            o
            if isinstance(o, Obstacle)
            else Obstacle.from_table(o, f"collision goal: obstacle {i}")
            for i, o in enumerate(self.obstacles)
        )
        exclude = tuple(e if isinstance(e, str) else _pair(e, "exclude") for e in self.exclude)
        pairs = None if self.pairs is None else tuple(_pair(p, "pairs") for p in self.pairs)
        if not self.self_collision and not obstacles:
            raise GoalError("collision goal: with self_collision off it needs obstacles")
        object.__setattr__(self, "d_min", float(d[0]))
        object.__setattr__(self, "obstacles", obstacles)
        object.__setattr__(self, "self_collision", bool(self.self_collision))
        object.__setattr__(self, "exclude", exclude)
        object.__setattr__(self, "pairs", pairs)
        object.__setattr__(self, "weight", check_weight(self.name, self.weight))

    # ---- values: d_min, then each obstacle's numbers ------------------------------------------
    def value_layout(self):
        """d_min, then each obstacle's numbers."""
        return (("d_min", 1),) + tuple(
            (f"obstacle{i}", len(o.values)) for i, o in enumerate(self.obstacles)
        )

    def values(self) -> np.ndarray:
        """d_min and the obstacles' numbers, packed."""
        return np.array([self.d_min, *(x for o in self.obstacles for x in o.values)], dtype=float)

    def _unpacked(self, values):
        v = np.asarray(values, dtype=float).reshape(-1)
        out, k = [], 1
        for o in self.obstacles:
            out.append(Obstacle(o.shape, tuple(v[k : k + len(o.values)])))
            k += len(o.values)
        return {"d_min": float(v[0]), "obstacles": tuple(out)}

    @property
    def site(self) -> None:
        """A collision goal reads capsules, not a site."""
        return None

    def structure(self) -> tuple:
        """What fixes the rows: the pair set and the obstacles' shapes."""
        shapes = tuple(o.shape for o in self.obstacles)
        return (self.kind, self.self_collision, self.exclude, self.pairs, shapes)

    # ---- written forms ------------------------------------------------------------------------
    @classmethod
    def parse_inline(cls, parts, weight, spec):
        """``collision`` or ``collision:d_min``."""
        if len(parts) > 1:
            raise GoalError(f"goal {spec!r}: expected collision or collision:d_min")
        d = inline_numbers(parts[0], 1, "d_min", spec)[0] if parts else 0.0
        return cls(d, weight=weight)

    def with_obstacles(self, specs) -> CollisionGoal:
        """A copy with obstacles added from inline specs (``--obstacle sphere:x,y,z:r``)."""
        more = tuple(s if isinstance(s, Obstacle) else obstacle_from_inline(s) for s in specs)
        return CollisionGoal(
            self.d_min,
            self.obstacles + more,
            self.self_collision,
            self.exclude,
            self.pairs,
            self.weight,
        )

    def to_table(self):
        """The TOML table: obstacles as tables, pairs as lists."""
        d = {"kind": self.kind, "d_min": self.d_min, "self_collision": self.self_collision}
        if self.obstacles:
            d["obstacles"] = [o.to_table() for o in self.obstacles]
        if self.exclude:
            d["exclude"] = [e if isinstance(e, str) else list(e) for e in self.exclude]
        if self.pairs is not None:
            d["pairs"] = [list(p) for p in self.pairs]
        d["weight"] = self.weight
        return d

    # ---- the pairs ----------------------------------------------------------------------------
    def capsule_pairs(self, figure) -> list[tuple[int, int]]:
        """Index pairs into ``figure.shapes`` that this goal keeps apart."""
        if not self.self_collision:
            return []
        return self_pairs(figure, self.exclude, self.pairs)

    def _moving(self, figure) -> list[int]:
        return [i for i, s in enumerate(figure.shapes) if s.parent is not None]

    def check(self, figure):
        """The figure must carry capsules, and the named ones exist."""
        if not figure.shapes:
            raise GoalError(f"{self.name}: figure {figure.name!r} has no collision capsules")
        try:
            n = len(self.capsule_pairs(figure)) + len(self.obstacles) * len(self._moving(figure))
        except GoalError as exc:
            raise GoalError(f"{self.name}: {exc}") from None
        if n == 0:
            raise GoalError(f"{self.name}: no pair of capsules or obstacle to keep apart")

    # ---- the NLP ------------------------------------------------------------------------------
    def distances(self, ctx, v):
        """Every pair's signed distance [m] (a column: self pairs, then obstacle × capsule)."""
        fig = ctx.figure
        ends = {}

        def world(i):
            if i not in ends:
                s = fig.shapes[i]
                R, p = ctx.link(s.parent)
                ends[i] = (p + ca.mtimes(R, ca.DM(s.a)), p + ca.mtimes(R, ca.DM(s.b)), s.radius)
            return ends[i]

        out = [capsule_capsule(*world(i), *world(j)) for i, j in self.capsule_pairs(fig)]
        k = 1
        for o in self.obstacles:
            vo = v[k : k + len(o.values)]
            k += len(o.values)
            out += [o.distance(vo, *world(i), CASADI) for i in self._moving(fig)]
        return ca.vertcat(*out)

    def residual(self, ctx, v):
        """rₖ = max(0, d_min − dₖ) [m]: zero for every pair at least d_min apart."""
        return ca.fmax(0, v[0] - self.distances(ctx, v))

    def constraint(self, ctx, v, tol):
        """One row per pair: dₖ − d_min ≥ −tol."""
        g = self.distances(ctx, v) - v[0]
        n = g.shape[0]
        return g, np.full(n, -tol), np.full(n, np.inf)

    def certificate(self, r, v, w, tol):
        """Met when no row exceeds the tolerance: the measure is the largest row."""
        return verdict.within(
            ca.mmax(r * r) if r.shape[0] else ca.SX(0), w * tol["penetration"] ** 2
        )

    # ---- the judge ----------------------------------------------------------------------------
    def errors(self, R, p, q):
        """Needs the figure: the judge calls :meth:`errors_in`."""
        raise GoalError(f"{self.name}: its error needs the figure's link frames (errors_in)")

    def numeric_distances(self, frames: FrameValues) -> np.ndarray:
        """Every pair's signed distance [m] at numeric frames, ``(P,)`` or ``(n, P)``."""
        fig = frames.figure
        A, B = [], []
        for s in fig.shapes:
            R, p = frames.link(s.parent)
            A.append(p + np.einsum("...ij,j->...i", R, s.a))
            B.append(p + np.einsum("...ij,j->...i", R, s.b))
        A, B = np.stack(A, axis=-2), np.stack(B, axis=-2)
        radius = np.array([s.radius for s in fig.shapes])
        parts = []
        pairs = self.capsule_pairs(fig)
        if pairs:
            i, j = np.array(pairs).T
            parts.append(
                capsule_capsule(
                    A[..., i, :],
                    B[..., i, :],
                    radius[i],
                    A[..., j, :],
                    B[..., j, :],
                    radius[j],
                    NUMPY,
                )
            )
        moving = self._moving(fig)
        for o in self.obstacles:
            v = np.asarray(o.values)
            parts.append(o.distance(v, A[..., moving, :], B[..., moving, :], radius[moving], NUMPY))
        return np.concatenate(parts, axis=-1)

    def errors_in(self, frames):
        """``penetration`` [m]: max(0, d_min − the least distance)."""
        d = self.numeric_distances(frames)
        pen = np.maximum(0.0, self.d_min - d.min(axis=-1))
        return {"penetration": pen if frames.batched else float(pen)}

    @classmethod
    def reachable(
        cls,
        figure,
        site,
        R,
        p,
        rng,
        weight=1.0,
        q=None,
        d_min=None,
        obstacles=(),
        self_collision=True,
        exclude=(),
        pairs=None,
        **options,
    ):
        """The template's pairs and obstacles with d_min the least distance at the random pose
        ``q`` (at most the template's ``d_min``), so that the pose meets it."""
        if q is None:
            raise GoalError("collision goals need the random pose to draw a reachable target")
        goal = cls(0.0, tuple(obstacles), self_collision, tuple(exclude), pairs, weight)
        least = float(goal.numeric_distances(frames_at(figure, q)).min())
        return replace(goal, d_min=least if d_min is None else min(float(d_min), least))

    # ---- the picture --------------------------------------------------------------------------
    def marker(self, view):
        """The checked capsules (translucent), the obstacles, and the closest pair's gap."""
        fig = view.figure
        frames = FrameValues(fig, view.q, view.site_R, view.site_p)
        used = sorted(
            {k for p in self.capsule_pairs(fig) for k in p}
            | (set(self._moving(fig)) if self.obstacles else set())
        )
        shapes = []
        for k in used:
            s = fig.shapes[k]
            R, p = frames.link(s.parent)
            pts, faces = capsule_mesh(p + R @ s.a, p + R @ s.b, s.radius)
            shapes.append(
                Shape(f"capsule:{s.name}", "surface", pts, faces=faces, status=False, opacity=0.3)
            )
        for i, o in enumerate(self.obstacles):
            shapes.append(_obstacle_shape(f"obstacle{i}", o, view.size))
        d = self.numeric_distances(frames)
        worst = int(np.argmin(d))
        a, b = self._closest_points(fig, frames, worst)
        shapes.append(segments("gap", a, b))
        return Marker(tuple(shapes), (a + b) / 2)

    def _closest_points(self, fig, frames, k):
        """Points marking pair k: the two capsules' centres (obstacles: its reference point)."""
        pairs = self.capsule_pairs(fig)

        def centre(i):
            s = fig.shapes[i]
            R, p = frames.link(s.parent)
            return p + R @ ((np.asarray(s.a) + np.asarray(s.b)) / 2)

        if k < len(pairs):
            return centre(pairs[k][0]), centre(pairs[k][1])
        moving = self._moving(fig)
        o = self.obstacles[(k - len(pairs)) // len(moving)]
        return centre(moving[(k - len(pairs)) % len(moving)]), np.asarray(o.values[0:3])


def _pair(p, what: str) -> tuple[str, str]:
    if isinstance(p, (list, tuple)) and len(p) == 2 and all(isinstance(x, str) and x for x in p):
        return (p[0], p[1])
    raise GoalError(f"collision goal: each {what} entry must be two capsule names; got {p!r}")


def _obstacle_shape(tag: str, o: Obstacle, size: float) -> Shape:
    v = np.asarray(o.values)
    if o.shape == "sphere":
        pts, faces = capsule_mesh(v[0:3], v[0:3], v[3])
    elif o.shape == "capsule":
        pts, faces = capsule_mesh(v[0:3], v[3:6], v[6])
    elif o.shape == "box":
        R = quat_to_matrix(v[6:10])
        pts = v[0:3] + box_corners(-v[3:6], v[3:6]) @ R.T
        faces = BOX_FACES
    else:  # a square of the half-space's plane, its side the scene's size
        n = v[0:3]
        helper = np.eye(3)[int(np.argmin(np.abs(n)))]
        x = np.cross(n, helper)
        x /= np.linalg.norm(x)
        y = np.cross(n, x)
        c = n * v[3]
        corners = [c + size * (sx * x + sy * y) for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        return polygon(tag, corners, opacity=0.25)
    return Shape(tag, "surface", pts, faces=faces, status=False, opacity=0.5)
