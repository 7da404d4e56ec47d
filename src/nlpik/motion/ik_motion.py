"""IK-driven motion: goals whose targets move along paths, solved frame by frame.

Each goal of the motion is a :class:`GoalTrack`:

* ``path`` — a position or pose goal whose target moves along a :class:`PathMotion` (a pose goal
  keeps the site's orientation at the start pose); ``origin = "start"`` makes the path's points
  offsets from the site's position at the start pose;
* ``hold`` — a position, orientation or pose goal held where the start pose puts the site (feet
  planted);
* ``follow`` — an aim or position goal whose target is another track's target plus an offset
  (the eyes follow the hand);
* ``fixed`` — any goal with a fixed target (:func:`nlpik.goals.goal_from_dict`).

The problem is built once (:func:`~nlpik.problem.build_problem`); every frame packs its targets
(:meth:`Problem.pack`) and calls :func:`~nlpik.solvers.solve` from the previous frame's solution
(warm start, the seed's "changes in the angles are incremental and small"), or from the start
pose for every frame when ``warm`` is false (the cold comparison).  Per frame: success (recomputed
FK), status, iterations, solve time, largest goal errors, the joint jump.  A frame whose solve
fails is flagged (``ok`` false) and kept: its returned pose is the frame (the previous frame's
pose if the back end returned none), and the next frame starts from it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from nlpik.errors import MotionError, choices
from nlpik.figure.figure import Figure
from nlpik.goals import AimGoal, Goal, OrientationGoal, PoseGoal, PositionGoal
from nlpik.kinematics import kinematics
from nlpik.motion.trajectory import PathMotion
from nlpik.problem import build_problem
from nlpik.solvers import solve

TRACK_MODES: tuple[str, ...] = ("path", "hold", "follow", "fixed")
_KINDS = {
    "path": ("position", "pose"),
    "hold": ("position", "orientation", "pose"),
    "follow": ("aim", "position"),
    "fixed": None,
}


@dataclass(frozen=True, eq=False)
class GoalTrack:
    """One goal of an IK motion (see the module docstring).

    Attributes:
        name: how other tracks refer to it (``follow``); default its site.
        mode: ``path``, ``hold``, ``follow`` or ``fixed``.
        kind: the goal kind.
        site: the end-effector site.
        motion: the path motion (``path``).
        origin: ``world`` or ``start`` (``path``).
        follow: the name of the followed track (``follow``).
        offset: added to the followed target [m] (``follow``).
        weight: the goal's weight; ``hard``: a constraint instead of an objective term.
        axis: the aimed axis of the site (aim).
        goal: the goal itself (``fixed``).
    """

    name: str
    mode: str
    kind: str
    site: str
    motion: PathMotion | None = None
    origin: str = "world"
    follow: str | None = None
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    weight: float = 1.0
    hard: bool = False
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)
    goal: Goal | None = None


def check_tracks(figure: Figure, tracks: list[GoalTrack], what: str = "ik.goals") -> None:
    """Refuse unknown modes, kinds, sites and followed names, with the valid choices."""
    if not tracks:
        raise MotionError(f"{what}: give at least one goal")
    names = [t.name for t in tracks]
    for i, t in enumerate(tracks):
        where = f"{what}[{i}]"
        if t.mode not in TRACK_MODES:
            raise MotionError(f"{where}: unknown mode {t.mode!r}; valid: {choices(TRACK_MODES)}")
        kinds = _KINDS[t.mode]
        if kinds is not None and t.kind not in kinds:
            raise MotionError(
                f"{where}.kind: a {t.mode} goal is one of {choices(kinds)}; got {t.kind!r}"
            )
        if t.site not in figure.site_index:
            raise MotionError(f"{where}.site: {figure.no_site(t.site)}")
        if t.mode == "follow":
            if t.follow not in names or t.follow == t.name:
                raise MotionError(
                    f"{where}.follow: no other goal named {t.follow!r}; valid: "
                    f"{choices([n for n in names if n != t.name])}"
                )
            if next(o for o in tracks if o.name == t.follow).mode == "follow":
                raise MotionError(
                    f"{where}.follow: {t.follow!r} follows another goal itself; follow a path, "
                    "hold or fixed goal"
                )
    seen = set()
    for i, n in enumerate(names):
        if n in seen:
            raise MotionError(
                f"{what}[{i}].name: {n!r} is used twice; give the goals distinct names"
            )
        seen.add(n)


def goals_per_frame(figure: Figure, tracks: list[GoalTrack], times, q_start) -> tuple[list, list]:
    """(soft goals per frame, hard goals per frame): lists of N lists in track order."""
    check_tracks(figure, tracks)
    times = np.asarray(times, dtype=float)
    P, R = kinematics(figure).sites(figure.check_q(q_start, "start pose"))
    at = {s: (P[i], R[i]) for s, i in figure.site_index.items()}
    target: dict[str, np.ndarray] = {}  # track name -> (N, 3) targets
    for t in tracks:
        p0, _ = at[t.site]
        if t.mode == "path":
            pos = t.motion.position(times)
            target[t.name] = pos + (p0 if t.origin == "start" else 0.0)
        elif t.mode == "hold":
            target[t.name] = np.tile(p0, (len(times), 1))
        elif t.mode == "fixed" and hasattr(t.goal, "target"):
            target[t.name] = np.tile(np.asarray(t.goal.target, dtype=float), (len(times), 1))
    soft, hard = [[] for _ in times], [[] for _ in times]
    for t in tracks:
        p0, R0 = at[t.site]
        x0, y0 = tuple(R0[:, 0]), tuple(R0[:, 1])
        if t.mode == "follow":
            if t.follow not in target:
                raise MotionError(
                    f"ik.goals: {t.name!r} follows {t.follow!r}, which has no target point"
                )
            tg = target[t.follow] + np.asarray(t.offset)
        else:
            tg = target.get(t.name)
        for k in range(len(times)):
            if t.mode == "fixed":
                g = t.goal
            elif t.kind == "position":
                g = PositionGoal(t.site, tuple(tg[k]), t.weight)
            elif t.kind == "pose":
                g = PoseGoal(t.site, tuple(tg[k]), x0, y0, t.weight)
            elif t.kind == "orientation":
                g = OrientationGoal(t.site, x0, y0, t.weight)
            else:
                g = AimGoal(t.site, tuple(tg[k]), t.weight, t.axis)
            (hard if t.hard else soft)[k].append(g)
    return soft, hard


@dataclass(frozen=True, eq=False)
class MotionSolve:
    """Frames of an IK motion and their diagnostics (columns as in :mod:`nlpik.motion.clip`)."""

    frames: np.ndarray
    diagnostics: dict
    build_time: float
    setup_time: float


def solve_motion(
    figure: Figure,
    soft: list,
    hard: list,
    q_start,
    solver: str = "auto",
    settings: dict | None = None,
    warm: bool = True,
    tolerances: dict | None = None,
    progress: Callable[[int, object], None] | None = None,
) -> MotionSolve:
    """Solve every frame's goals (module docstring); ``progress(k, result)`` after frame k."""
    q_start = figure.check_q(q_start, "start pose").astype(float)
    problem = build_problem(figure, soft[0], hard[0], tolerances=tolerances)
    n = len(soft)
    cols = {
        k: np.zeros(n)
        for k in (
            "iterations",
            "solve_time",
            "objective",
            "error_position",
            "error_orientation",
            "error_aim",
        )
    }
    ok = np.zeros(n, bool)
    status = np.empty(n, dtype=object)
    frames = np.empty((n, figure.dof))
    prev = q_start
    setup = 0.0
    for k in range(n):
        p = problem.pack(soft[k], hard[k])
        res = solve(problem, solver, settings, q0=prev if warm else q_start, p=p)
        if k == 0:
            setup = float(res.setup_time)
        q = res.q if np.all(np.isfinite(res.q)) else prev
        frames[k] = q
        ok[k] = bool(res.success)
        status[k] = res.status.value
        cols["iterations"][k] = res.iterations
        cols["solve_time"][k] = res.solve_time
        cols["objective"][k] = res.objective
        for m in ("position", "orientation", "aim"):
            cols[f"error_{m}"][k] = res.max_error(m)
        prev = q
        if progress is not None:
            progress(k, res)
    diag = {"ok": ok, "status": status.astype(str), **cols}
    diag = {k: v for k, v in diag.items() if not (k.startswith("error_") and np.all(np.isnan(v)))}
    return MotionSolve(frames, diag, float(problem.build_time), setup)
