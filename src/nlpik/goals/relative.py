"""Relative goal: any goal kind on a site, expressed in the frame of another site, both moving.

A hand relative to the other hand (carrying a box), a foot relative to the pelvis, a closed loop.
The inner goal (position, orientation, pose, aim, line, ...) sees its site's frame relative to
the reference site ``frame``: R = R_fᵀ R_s, p = R_fᵀ (p_s − p_f); its target is in the reference
frame's coordinates.  Everything the inner kind says — residual, hard form, error measures,
certificate — holds of that relative frame, so a soft relative goal is least squares like its
inner kind and runs on every back end that takes soft goals.

Written inline as ``relative:FRAME:<inner goal inline>``, e.g.
``relative:right_hand:position:left_hand:0,0.3,0``; in TOML as
``{ kind = "relative", frame = "right_hand", goal = { kind = "position", site = "left_hand",
target = [0, 0.3, 0] } }``.  The two sites must differ.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca
import numpy as np

from nlpik.errors import GoalError
from nlpik.goals.base import Goal, GoalContext, check_weight
from nlpik.goals.frame_values import frames_at
from nlpik.goals.marker import Marker, MarkerView
from nlpik.goals.registry import GOAL_KINDS, register_goal


@register_goal
@dataclass(frozen=True)
class RelativeGoal(Goal):
    """The inner ``goal`` of a site, in the frame of the site ``frame``."""

    frame: str
    goal: Goal
    weight: float = 1.0

    template_keys = {"frame": "name", "goal": "name"}
    kind = "relative"
    inline = "relative:FRAME:<goal inline>"

    def __post_init__(self) -> None:
        goal = self.goal
        if isinstance(goal, dict):
            from nlpik.goals.spec import goal_from_dict

            goal, hard = goal_from_dict(goal, "relative goal: goal")
            if hard:
                raise GoalError("relative goal: mark the relative goal hard, not its inner goal")
        if not isinstance(goal, Goal) or not goal.takes_site() or isinstance(goal, RelativeGoal):
            raise GoalError(
                "relative goal: goal must be a goal of a site (position, orientation, pose, aim, "
                f"line, ...); got {goal!r}"
            )
        if not isinstance(self.frame, str) or not self.frame:
            raise GoalError(f"relative goal: frame must be a site name; got {self.frame!r}")
        if self.frame == goal.site:
            raise GoalError(
                f"relative goal: its site and its frame are the same site {self.frame!r}; a goal "
                "relative to another site needs two different sites"
            )
        object.__setattr__(self, "goal", goal)
        object.__setattr__(self, "weight", check_weight(self.name, self.weight))

    # ---- identity and values: the inner goal's -------------------------------------------------
    @property
    def site(self) -> str:
        """The inner goal's site."""
        return self.goal.site

    @property
    def name(self) -> str:
        """``<inner name>@<frame>``."""
        return f"{self.goal.name}@{self.frame}"

    def value_layout(self):
        """The inner goal's values."""
        return self.goal.value_layout()

    def values(self) -> np.ndarray:
        """The inner goal's values."""
        return self.goal.values()

    def structure(self) -> tuple:
        """Kind, frame and the inner goal's structure."""
        return (self.kind, self.frame, self.goal.structure())

    def with_values(self, values):
        """A copy whose inner goal has new values."""
        return RelativeGoal(self.frame, self.goal.with_values(values), self.weight)

    def at_values(self, values, weight):
        """A copy whose inner goal has new values, not validated again."""
        new = object.__new__(RelativeGoal)
        new.__dict__.update(frame=self.frame, goal=self.goal.at_values(values, 1.0))
        new.__dict__["weight"] = float(weight)
        return new

    # ---- written forms -------------------------------------------------------------------------
    @classmethod
    def parse_inline(cls, parts, weight, spec):
        """``relative:FRAME:kind:SITE:...``: the frame, then the inner goal's inline form."""
        if len(parts) < 2 or parts[1] not in GOAL_KINDS or not GOAL_KINDS[parts[1]].inline:
            raise GoalError(
                f"goal {spec!r}: expected {cls.inline}, e.g. relative:right_hand:"
                "position:left_hand:0,0.3,0"
            )
        inner = GOAL_KINDS[parts[1]].parse_inline(parts[2:], 1.0, spec)
        return cls(parts[0], inner, weight)

    def to_table(self):
        """``{kind, frame, goal = {...}, weight}``."""
        return {
            "kind": self.kind,
            "frame": self.frame,
            "goal": self.goal.to_table(),
            "weight": self.weight,
        }

    def check(self, figure):
        """Both sites must exist (the inner goal checks its own)."""
        self.goal.check(figure)
        if self.frame not in figure.site_index:
            raise GoalError(f"{self.name}: {figure.no_site(self.frame)}")

    # ---- the NLP: the inner goal over the relative frame ----------------------------------------
    def _relative(self, ctx: GoalContext) -> GoalContext:
        Rf, pf = ctx.frame(self.frame)
        Rs, ps = ctx.frame(self.goal.site)
        rel = (ca.mtimes(Rf.T, Rs), ca.mtimes(Rf.T, ps - pf))

        def frame_of(site):
            if site != self.goal.site:
                raise GoalError(f"{self.name}: the inner goal reads site {site!r}")
            return rel

        return GoalContext(frame_of, ctx.q, ctx.kinematics)

    def residual(self, ctx, v):
        """The inner goal's residual at the relative frame."""
        return self.goal.residual(self._relative(ctx), v)

    def constraint(self, ctx, v, tol):
        """The inner goal's hard form at the relative frame."""
        return self.goal.constraint(self._relative(ctx), v, tol)

    def certificate(self, r, v, w, tol):
        """The inner goal's certificate: its rows are the same function of the relative frame."""
        return self.goal.certificate(r, v, w, tol)

    def relaxed_scales(self):
        """The inner goal's."""
        return self.goal.relaxed_scales()

    # ---- the judge ------------------------------------------------------------------------------
    def errors(self, R, p, q):
        """Needs both sites: the judge calls :meth:`errors_in`."""
        raise GoalError(f"{self.name}: its error needs both sites' frames (errors_in)")

    def relative_frame(self, frames):
        """(R, p) of the site in the reference frame, numeric (batched like ``frames``)."""
        Rf, pf = frames.site(self.frame)
        Rs, ps = frames.site(self.goal.site)
        Rt = np.swapaxes(Rf, -1, -2)
        return Rt @ Rs, np.einsum("...ij,...j->...i", Rt, ps - pf)

    def errors_in(self, frames):
        """The inner goal's errors at the relative frame."""
        R, p = self.relative_frame(frames)
        if frames.batched:
            return self.goal.errors_many(R, p, frames.q)
        return self.goal.errors(R, p, frames.q)

    @classmethod
    def reachable(
        cls, figure, site, R, p, rng, weight=1.0, q=None, frame=None, goal="position", **options
    ):
        """The inner kind's reachable goal (``goal``, default position) in the frame of ``frame``
        (default: the first other site) at the random pose ``q``."""
        if q is None:
            raise GoalError("relative goals need the random pose to draw a reachable target")
        frame = frame or next(s.name for s in figure.sites if s.name != site)
        fake = cls(frame, GOAL_KINDS["position"](site, (0.0, 0.0, 0.0)))
        Rr, pr = fake.relative_frame(frames_at(figure, q))
        inner = GOAL_KINDS[goal].reachable(figure, site, Rr, pr, rng, 1.0, q=q, **options)
        return cls(frame, inner, weight)

    # ---- the picture: the inner marker, carried by the reference frame ---------------------------
    def marker(self, view):
        """The inner goal's marker, drawn where the reference frame puts it."""
        Rf, pf = view.frame(self.frame)
        R, p = self.relative_frame(_Sites(view))
        i = view.figure.site_index[self.goal.site]
        site_R, site_p = view.site_R.copy(), view.site_p.copy()
        site_R[i], site_p[i] = R, p
        inner = self.goal.marker(MarkerView(view.figure, view.q, site_R, site_p, view.size))

        def world(pts):
            return np.asarray(pts, dtype=float) @ Rf.T + pf

        shapes = tuple(dataclasses.replace(s, points=world(s.points)) for s in inner.shapes)
        return Marker(shapes, None if inner.anchor is None else world(inner.anchor))


class _Sites:
    """A marker view read as numeric frames (what :meth:`RelativeGoal.relative_frame` reads)."""

    def __init__(self, view) -> None:
        self.view = view

    def site(self, name):
        return self.view.frame(name)
