"""Motion configs (TOML) → a validated :class:`MotionConfig`; every key is in docs/motion.md.

::

    [motion]       name, description, duration [s], fps, units ("deg" | "rad")
    [figure]       name = "<built-in>" (params = {...}) or file = "<.bvh/.urdf/.toml>"
    [velocity]     kind, ease, accelerate, decelerate, keys      (the default velocity curve)
    [inbetween]    rotation ("squad" | "slerp"), scalar ("natural" | "pchip" | "linear")
    [[keyframes]]  time, values | joints | pose = "rest"          (keyframed motion)
    [root]         path = {...}, origin, velocity, follow, joint  (the root along a path)
    [ik]           solver, settings, start, warm, tolerances      (IK-driven motion)
    [[ik.goals]]   kind, site, path | hold | follow | target ..., weight, hard
    [video]        size, elev, azim, trail

A config is keyframed (``[[keyframes]]``, optionally with ``[root]``) or IK-driven (``[ik]``).
Errors are :class:`~nlpik.errors.ConfigError` naming the file, the key path and what is valid,
with a "did you mean" for misspelt keys (:mod:`nlpik.config.validate`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nlpik.config.overrides import read_config
from nlpik.config.validate import Source, Table, join, numbers, one_of, positive, type_name
from nlpik.errors import ConfigError, NlpikError
from nlpik.figure.figure import Figure
from nlpik.motion.config_parts import (
    IKSpec,
    RootSpec,
    VideoSpec,
    ik_spec,
    path_motion_of,
    root_spec,
    velocity_of,
    video_spec,
)
from nlpik.motion.inbetween import SCALAR_METHODS
from nlpik.motion.keyframes import ANGLE_UNITS, Keyframe, KeyframeSet, resolve_keyframes
from nlpik.motion.orientation import ROTATION_METHODS
from nlpik.motion.velocity import VelocityCurve

TOP_KEYS = ("motion", "figure", "velocity", "inbetween", "keyframes", "root", "ik", "video")


@dataclass(frozen=True, eq=False)
class MotionConfig:
    """A validated motion config (see the module docstring and docs/motion.md)."""

    path: str
    text: str
    name: str
    description: str
    figure: Figure
    duration: float
    fps: float
    units: str
    velocity: VelocityCurve
    mode: str  # "keyframes" or "ik"
    rotation: str = "squad"
    scalar: str = "natural"
    keyframes: KeyframeSet | None = None
    root: RootSpec | None = None
    ik: IKSpec | None = None
    video: VideoSpec = field(default_factory=VideoSpec)


def load_motion_config(path: str | Path, overrides=(), text: str | None = None) -> MotionConfig:
    """Read ``path`` (or ``text`` standing for it), apply ``--set`` overrides, validate."""
    path, src, text, data = read_config(path, overrides, text, "motion config")
    try:
        return _validate(src, path, text, data)
    except ConfigError:
        raise
    except NlpikError as exc:  # from the motion and figure code: prefix the file once
        msg = str(exc)
        raise ConfigError(msg if msg.startswith(str(path)) else f"{path}: {msg}") from None


def _validate(src: Source, path: Path, text: str, data: dict) -> MotionConfig:
    top = Table(src, data, "", TOP_KEYS)
    m = Table(
        src, data.get("motion", {}), "motion", ("name", "description", "duration", "fps", "units")
    )
    name = m.get(
        "name",
        "str",
        path.stem,
        lambda v: None if v.strip() and "/" not in v else "must be a non-empty name without '/'",
    )
    duration = m.get("duration", "float", 4.0, positive)
    fps = m.get("fps", "float", 30.0, positive)
    units = m.get("units", "str", "deg", one_of(ANGLE_UNITS))
    figure = _figure(src, top.get("figure", "table", None), path.parent)
    velocity = velocity_of(src, data.get("velocity"), "velocity")
    ib = Table(src, data.get("inbetween", {}), "inbetween", ("rotation", "scalar"))
    rotation = ib.get("rotation", "str", "squad", one_of(ROTATION_METHODS))
    scalar = ib.get("scalar", "str", "natural", one_of(SCALAR_METHODS))
    has_keys, has_ik = "keyframes" in data, "ik" in data
    if has_keys == has_ik:
        raise top.error(
            None,
            "give either [[keyframes]] (keyframed motion, optionally with [root]) or [ik] "
            "(IK-driven motion)" + (", not both" if has_keys else ""),
        )
    video = video_spec(src, data.get("video", {}), figure)
    common = dict(
        path=str(path),
        text=text,
        name=name,
        description=m.get("description", "str", ""),
        figure=figure,
        duration=duration,
        fps=fps,
        units=units,
        velocity=velocity,
        rotation=rotation,
        scalar=scalar,
        video=video,
    )
    if has_ik:
        if "root" in data:
            raise top.error(
                "root",
                "[root] drives keyframed motion; in IK-driven motion move goals along "
                "paths ([[ik.goals]] with path = {...})",
            )
        ik = ik_spec(src, data["ik"], figure, duration, velocity, units)
        return MotionConfig(mode="ik", ik=ik, **common)
    keys = _keyframes(src, top.get("keyframes", "list"), figure, duration, units)
    root = None
    if "root" in data:
        root = root_spec(src, data["root"], figure, duration, velocity, keys)
    return MotionConfig(mode="keyframes", keyframes=keys, root=root, **common)


def _figure(src: Source, data, base: Path) -> Figure:
    from nlpik.figure.io import load_figure

    if data is None:
        raise src.error(
            "figure",
            'missing [figure] table; give name = "humanoid" (a built-in) or file = "<path>.bvh"',
        )
    t = Table(src, data, "figure", ("name", "file", "params"))
    if ("name" in t) == ("file" in t):
        raise t.error(
            None, 'give either name = "<built-in>" (e.g. "chain-30", "humanoid") or file = "<path>"'
        )
    key = "name" if "name" in t else "file"
    spec = t.get(key, "str")
    source = spec if key == "name" else str((base / spec).resolve())
    try:
        return load_figure(source, **t.get("params", "table", {}))
    except NlpikError as exc:
        raise t.error(key, str(exc)) from None
    except OSError as exc:
        raise t.error(key, f"cannot read {source}: {exc}") from None


def _keyframes(
    src: Source, tables: list, figure: Figure, duration: float, units: str
) -> KeyframeSet:
    if not tables:
        raise src.error("keyframes", "give at least one [[keyframes]] table")
    keys = []
    for i, data in enumerate(tables):
        where = join("keyframes", i)
        if not isinstance(data, dict):
            raise src.error(where, f"must be a table; got {type_name(data)} {data!r}")
        t = Table(src, data, where, ("time", "values", "joints", "pose"))
        time = t.get("time", "float", check=lambda v: None if v >= 0 else "must be >= 0 [s]")
        if time > duration + 1e-9:
            raise t.error(
                "time", f"{time:g} s is after the clip's end (motion.duration = {duration:g} s)"
            )
        given = [k for k in ("values", "joints", "pose") if k in t]
        if len(given) != 1:
            raise t.error(
                None,
                "give one of values = [...] (every coordinate), joints = {name = value, ...} "
                '(the rest held) or pose = "rest"',
            )
        if "pose" in t:
            t.get("pose", "str", check=one_of(("rest",)))
            keys.append(Keyframe(time, values=tuple(figure.rest * _to_units(figure, units))))
        elif "values" in t:
            keys.append(Keyframe(time, values=numbers(src, t.at("values"), t.data["values"])))
        else:
            joints = t.get("joints", "table")
            if not joints:
                raise t.error(
                    "joints", "name at least one joint, e.g. joints = { right_elbow = -90 }"
                )
            keys.append(Keyframe(time, joints=tuple(joints.items())))
    return resolve_keyframes(figure, keys, units=units, what=f"{src.file}: keyframes")


def _to_units(figure: Figure, units: str) -> np.ndarray:
    """Factors from radians to ``units`` per coordinate (prismatic coordinates stay metres)."""
    f = 180.0 / np.pi if units == "deg" else 1.0
    return np.array([f if j.type in ("revolute", "ball") else 1.0 for j in figure.dof_joints])


__all__ = ["MotionConfig", "load_motion_config", "path_motion_of", "velocity_of"]
