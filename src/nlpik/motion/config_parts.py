"""The sub-tables of a motion config: paths, velocity curves, [root], [ik], [video].

Used by :mod:`nlpik.motion.config`; every error names the file and the key path.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from nlpik.config.validate import Source, Table, join, numbers, one_of, tolerances, type_name
from nlpik.errors import NlpikError
from nlpik.figure.figure import Figure
from nlpik.goals.spec import goal_from_dict
from nlpik.motion.ik_motion import GoalTrack, check_tracks
from nlpik.motion.keyframes import Keyframe, KeyframeSet, resolve_keyframes
from nlpik.motion.paths import PARAMETERIZATIONS, PATH_KINDS, motion_path
from nlpik.motion.root_motion import root_translation_joint, rotation_joint_below
from nlpik.motion.trajectory import PathMotion, path_motion
from nlpik.motion.velocity import VELOCITY_KINDS, VelocityCurve, velocity_curve

VELOCITY_KEYS = ("kind", "ease", "accelerate", "decelerate", "keys")
PATH_KEYS = ("kind", "points", "parameterization", "closed")
ORIGINS = ("world", "start")


@dataclass(frozen=True, eq=False)
class RootSpec:
    """[root]: the root translation joint along a path; ``origin``: world or start (offsets)."""

    joint: str
    motion: PathMotion
    origin: str = "world"
    follow: str | None = None  # the rotation joint turned with the path, when follow = true


@dataclass(frozen=True, eq=False)
class IKSpec:
    """[ik]: back end, its settings, start pose, warm starts, tolerances and the goal tracks."""

    solver: str
    settings: dict
    start: np.ndarray
    warm: bool
    tolerances: dict
    tracks: tuple[GoalTrack, ...]


@dataclass(frozen=True)
class VideoSpec:
    """[video]: frame size [px], camera angles [deg], sites whose paths are drawn."""

    size: tuple[int, int] = (640, 480)
    elev: float = 15.0
    azim: float = -60.0
    trail: tuple[str, ...] = field(default=())


def velocity_of(
    src: Source, data, path: str, default: VelocityCurve | None = None
) -> VelocityCurve:
    """A velocity curve from the table at ``path`` (missing: ``default``, else constant)."""
    if data is None:
        return default or VelocityCurve()
    t = Table(src, data, path, VELOCITY_KEYS)
    kind = t.get("kind", "str", "constant", one_of(VELOCITY_KINDS))
    keys = t.get("keys", "list", None)
    if kind == "keys" and not keys:
        raise t.error(
            "keys" if "keys" in t else None,
            'kind = "keys" needs keys = [[t, s], ...] (time and distance fractions)',
        )
    if kind != "keys" and keys is not None:
        raise t.error("keys", f'keys apply to kind = "keys", not {kind!r}')
    return velocity_curve(
        kind,
        t.get("ease", "str", "in-out"),
        t.get("accelerate", "float", 0.25),
        t.get("decelerate", "float", 0.25),
        keys,
        what=f"{src.file}: {path}",
    )


def path_motion_of(
    src: Source, data, path: str, velocity: VelocityCurve, duration: float
) -> PathMotion:
    """A :class:`PathMotion` from a path table ``{kind, points, parameterization, closed}``."""
    t = Table(src, data, path, PATH_KEYS)
    kind = t.get("kind", "str", "catmull-rom", one_of(PATH_KINDS))
    pts = t.get("points", "list")
    for i, p in enumerate(pts):
        numbers(src, join(t.at("points"), i), p, 3)
    param = t.get("parameterization", "str", None, one_of(PARAMETERIZATIONS))
    closed = t.get("closed", "bool", False)
    mp = motion_path(kind, pts, param, closed, what=f"{src.file}: {path}")
    return path_motion(mp, velocity, duration, what=f"{src.file}: {path}")


def root_spec(
    src: Source, data, figure: Figure, duration: float, velocity: VelocityCurve, keys: KeyframeSet
) -> RootSpec:
    """[root] of a keyframed config."""
    t = Table(src, data, "root", ("path", "origin", "velocity", "follow", "joint"))
    where = f"{src.file}: root"
    joint = root_translation_joint(figure, t.get("joint", "str", None), what=where)
    for i, named in enumerate(keys.named):
        if joint.name in named and len(named) < len([j for j in figure.joints if j.dof]):
            raise src.error(
                f"keyframes[{i}].joints.{joint.name}",
                "the root translation comes from [root].path; do not key it as well",
            )
    vel = velocity_of(src, t.get("velocity", "table", None), t.at("velocity"), velocity)
    motion = path_motion_of(src, t.get("path", "table"), t.at("path"), vel, duration)
    follow = None
    if t.get("follow", "bool", False):
        follow = rotation_joint_below(figure, joint, what=where).name
    return RootSpec(joint.name, motion, t.get("origin", "str", "world", one_of(ORIGINS)), follow)


_GOAL_KEYS = (
    "name",
    "kind",
    "site",
    "path",
    "origin",
    "velocity",
    "hold",
    "follow",
    "offset",
    "weight",
    "hard",
    "axis",
)


def _track(src: Source, data, path: str, duration: float, velocity: VelocityCurve) -> GoalTrack:
    if not isinstance(data, dict):
        raise src.error(path, f"must be a table; got {type_name(data)} {data!r}")
    modes = [m for m in ("path", "hold", "follow") if m in data]
    if not modes:  # a goal with a fixed target: any goal kind, read by the goal parser
        try:
            goal, hard = goal_from_dict(data, where=f"{src.file}: {path}")
        except NlpikError as exc:
            raise src.error(
                path, f'{exc} (or give path = {{...}}, hold = true or follow = "<goal>")'
            ) from None
        return GoalTrack(
            goal.site if hasattr(goal, "site") else goal.kind,
            "fixed",
            goal.kind,
            getattr(goal, "site", ""),
            weight=goal.weight,
            hard=hard,
            goal=goal,
        )
    t = Table(src, data, path, _GOAL_KEYS)
    if len(modes) > 1:
        raise t.error(None, f"give one of path, hold and follow; got {', '.join(modes)}")
    mode = modes[0]
    site = t.get("site", "str")
    kind = t.get("kind", "str")
    common = dict(
        name=t.get("name", "str", site),
        mode=mode,
        kind=kind,
        site=site,
        weight=t.get("weight", "float", 1.0, lambda v: None if v >= 0 else "must be >= 0"),
        hard=t.get("hard", "bool", False),
    )
    if kind == "aim":
        common["axis"] = (
            numbers(src, t.at("axis"), t.data["axis"], 3) if "axis" in t else (1.0, 0.0, 0.0)
        )
    elif "axis" in t:
        raise t.error("axis", "axis applies to aim goals")
    extra = {"path": ("origin", "velocity"), "follow": ("offset",), "hold": ()}[mode]
    for key in ("origin", "velocity", "offset"):
        if key in t and key not in extra:
            raise t.error(key, f"{key} does not apply to a {mode} goal")
    if mode == "hold":
        if t.get("hold", "bool") is not True:
            raise t.error(
                "hold",
                "write hold = true (held where the start pose puts the site), or leave it out",
            )
        return GoalTrack(**common)
    if mode == "follow":
        offset = (
            numbers(src, t.at("offset"), t.data["offset"], 3) if "offset" in t else (0.0, 0.0, 0.0)
        )
        return GoalTrack(follow=t.get("follow", "str"), offset=offset, **common)
    vel = velocity_of(src, t.get("velocity", "table", None), t.at("velocity"), velocity)
    motion = path_motion_of(src, t.get("path", "table"), t.at("path"), vel, duration)
    return GoalTrack(
        motion=motion, origin=t.get("origin", "str", "world", one_of(ORIGINS)), **common
    )


def ik_spec(
    src: Source, data, figure: Figure, duration: float, velocity: VelocityCurve, units: str
) -> IKSpec:
    """[ik] and its [[ik.goals]]."""
    from nlpik.solvers import get_solver, resolve_settings

    t = Table(src, data, "ik", ("solver", "settings", "start", "warm", "tolerances", "goals"))
    solver = t.get("solver", "str", "auto")
    try:
        cls = get_solver(solver)
    except NlpikError as exc:
        raise t.error("solver", str(exc)) from None
    try:
        settings = resolve_settings(cls, {"history": False, **t.get("settings", "table", {})})
    except NlpikError as exc:
        raise t.error("settings", str(exc)) from None
    ok, why = cls.available()
    if not ok:
        raise t.error("solver", f"{solver!r} is not available here: {why}")
    start = _start(src, t, figure, units)
    goals = t.get("goals", "list", None)
    if not goals:
        raise t.error("goals" if "goals" in t else None, "give at least one [[ik.goals]] table")
    tracks = [_track(src, g, join("ik.goals", i), duration, velocity) for i, g in enumerate(goals)]
    try:
        check_tracks(figure, tracks, what=f"{src.file}: ik.goals")
    except NlpikError as exc:
        raise src.error("", str(exc).removeprefix(f"{src.file}: ")) from None
    return IKSpec(
        solver,
        settings,
        start,
        t.get("warm", "bool", True),
        tolerances(src, t, "tolerances"),
        tuple(tracks),
    )


def _start(src: Source, t: Table, figure: Figure, units: str) -> np.ndarray:
    value = t.get("start", "any", "rest")
    where = f"{src.file}: ik.start"
    if value == "rest":
        return figure.rest.copy()
    if isinstance(value, list):
        key = Keyframe(0.0, values=numbers(src, t.at("start"), value))
    elif isinstance(value, dict):
        key = Keyframe(0.0, joints=tuple(value.items()))
    else:
        raise t.error(
            "start",
            f'must be "rest", an array of {figure.dof} numbers or a table '
            "{joint = value, ...}; got {value!r}",
        )
    return resolve_keyframes(figure, [key], units=units, what=where).poses[0]


def video_spec(src: Source, data, figure: Figure) -> VideoSpec:
    """[video]."""
    t = Table(src, data, "video", ("size", "elev", "azim", "trail"))
    size = VideoSpec.size
    if "size" in t:
        w, h = numbers(src, t.at("size"), t.data["size"], 2)
        if not (w >= 16 and h >= 16 and w == int(w) and h == int(h)):
            raise t.error(
                "size", f"must be two whole numbers of pixels >= 16; got {t.data['size']!r}"
            )
        size = (int(w), int(h))
    trail = t.get("trail", "list", [])
    for i, s in enumerate(trail):
        if s not in figure.site_index:
            raise src.error(join(t.at("trail"), i), figure.no_site(s))
    return VideoSpec(
        size, t.get("elev", "float", 15.0), t.get("azim", "float", -60.0), tuple(trail)
    )


__all__ = [
    "IKSpec",
    "RootSpec",
    "VideoSpec",
    "ik_spec",
    "path_motion_of",
    "root_spec",
    "velocity_of",
    "video_spec",
]
