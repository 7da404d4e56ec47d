"""Keyframes of a hierarchical figure: poses at times.

A keyframe is a time [s] and either a full joint vector or a few named joints; the joints a
keyframe does not name are held at their value in the keyframe before it (the first keyframe
starts from a base pose, by default the rest pose).  A joint's value is a number for a 1-DoF
joint and an array with one number per axis for a multi-axis joint; a single coordinate of a
multi-axis joint may also be named as ``name[i]`` (:attr:`Figure.dof_names`).  Revolute values
are in ``units`` (radians or degrees), prismatic values always in metres.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass

import numpy as np

from nlpik.errors import MotionError, choices
from nlpik.figure.figure import Figure

ANGLE_UNITS: tuple[str, ...] = ("rad", "deg")


@dataclass(frozen=True)
class Keyframe:
    """One key as given: ``time`` [s] and ``values`` (full vector) or ``joints`` (name → value)."""

    time: float
    values: tuple[float, ...] | None = None
    joints: tuple[tuple[str, object], ...] = ()


@dataclass(frozen=True, eq=False)
class KeyframeSet:
    """Resolved keys of one figure.

    Attributes:
        figure: the figure.
        times: ``(K,)`` strictly increasing key times [s].
        poses: ``(K, dof)`` full joint vectors [rad, m], holds filled in.
        named: per key, the joint names it set (all joints for a full vector).
    """

    figure: Figure
    times: np.ndarray
    poses: np.ndarray
    named: tuple[frozenset, ...]


def _hint(name: str, valid) -> str:
    close = difflib.get_close_matches(name, list(valid), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def resolve_keyframes(
    figure: Figure, keys, base=None, units: str = "rad", what: str = "keyframes"
) -> KeyframeSet:
    """Check ``keys`` (a sequence of :class:`Keyframe`) and fill in the held joints.

    Args:
        figure: the figure the poses are for.
        keys: keyframes in any order of listing, but with distinct times.
        base: the pose the first keyframe starts from (default: the rest pose).
        units: ``rad`` or ``deg`` for revolute values.
        what: how errors name the keys (``file: keyframes``); key i is ``what[i]``.

    Raises:
        MotionError: no keys, duplicate or non-finite times, a full vector of the wrong length,
            an unknown joint (with the valid names and a "did you mean"), a value of the wrong size.
    """
    if units not in ANGLE_UNITS:
        raise MotionError(f"{what}: unknown angle units {units!r}; valid: {choices(ANGLE_UNITS)}")
    keys = list(keys)
    if not keys:
        raise MotionError(f"{what}: give at least one keyframe")
    times = np.array([float(k.time) for k in keys])
    for i, t in enumerate(times):
        if not np.isfinite(t) or t < 0:
            raise MotionError(
                f"{what}[{i}].time: must be a finite time >= 0 [s]; got {keys[i].time!r}"
            )
    order = np.argsort(times, kind="stable")
    for a, b in zip(order[:-1], order[1:], strict=False):
        if times[a] == times[b]:
            raise MotionError(
                f"{what}[{b}].time: {times[b]:g} s repeats keyframes[{a}].time; "
                "each keyframe needs its own time"
            )
    scale = np.where(
        [j.type in ("revolute", "ball") for j in figure.dof_joints],
        np.pi / 180.0 if units == "deg" else 1.0,
        1.0,
    )
    prev = (
        figure.rest.copy()
        if base is None
        else figure.check_q(base, f"{what}: base pose").astype(float)
    )
    poses, named = [], []
    for i in order:
        k = keys[i]
        where = f"{what}[{i}]"
        if (k.values is None) == (not k.joints):
            raise MotionError(
                f"{where}: give either values = [...] ({figure.dof} numbers, every joint) or "
                "joints = {name = value, ...} (the rest held), not both or neither"
            )
        q = prev.copy()
        if k.values is not None:
            v = np.asarray(k.values, dtype=float).ravel()
            if v.size != figure.dof:
                raise MotionError(
                    f"{where}.values: has {v.size} numbers; figure {figure.name!r} has "
                    f"{figure.dof} joint coordinates ({', '.join(figure.dof_names[:6])}, ...)"
                )
            if not np.all(np.isfinite(v)):
                raise MotionError(f"{where}.values: must be finite")
            q = v * scale
            names = frozenset(j.name for j in figure.joints if j.dof and not j.mimic)
        else:
            names = set()
            for name, value in k.joints:
                q, joint = _set(figure, q, name, value, scale, f"{where}.joints.{name}")
                names.add(joint)
            names = frozenset(names)
        _check_limits(figure, q, k, where, units)
        poses.append(q)
        named.append(names)
        prev = q
    return KeyframeSet(figure, times[order], np.array(poses), tuple(named))


def _set(figure: Figure, q: np.ndarray, name: str, value, scale: np.ndarray, where: str):
    if name in figure.joint_index:
        joint = figure.joint(name)
        sl = figure.dof_slice(name)
        if joint.dof == 0:
            raise MotionError(f"{where}: joint {name!r} is fixed (no coordinates to key)")
        if joint.mimic:
            raise MotionError(
                f"{where}: joint {name!r} mimics {joint.mimic[0]!r} (no coordinate "
                f"of its own); key {joint.mimic[0]!r}"
            )
    elif name in figure.dof_index:
        i = figure.dof_index[name]
        sl = slice(i, i + 1)
        joint = next(j for j in figure.joints if name in j.dof_names)
    else:
        valid = [j.name for j in figure.joints if j.dof]
        raise MotionError(
            f"{where}: figure {figure.name!r} has no joint {name!r}{_hint(name, valid)}; "
            f"valid joints: {choices(valid)}"
        )
    n = sl.stop - sl.start
    try:
        v = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        raise MotionError(
            f"{where}: must be a number or an array of {n} numbers; got {value!r}"
        ) from None
    if v.size != n:
        what = (
            "a number"
            if n == 1
            else f"{n} numbers (one per axis: {', '.join(figure.dof_names[sl])})"
        )
        raise MotionError(f"{where}: joint {joint.name!r} takes {what}; got {v.size}")
    if not np.all(np.isfinite(v)):
        raise MotionError(f"{where}: must be finite; got {v.tolist()}")
    q = q.copy()
    q[sl] = v * scale[sl]
    return q, joint.name


def _check_limits(figure: Figure, q: np.ndarray, key: Keyframe, where: str, units: str) -> None:
    """A keyframe outside the joint limits is an error (inbetweens are clamped, keys are not)."""
    bad = np.flatnonzero((q < figure.lower - 1e-12) | (q > figure.upper + 1e-12))
    if not bad.size:
        return
    i = int(bad[0])
    name = figure.dof_names[i]
    joint = next(j for j in figure.joints if name in j.dof_names)
    turns = joint.type in ("revolute", "ball")
    deg = units == "deg" and turns
    f = 180.0 / np.pi if deg else 1.0
    unit = "deg" if deg else ("rad" if turns else "m")
    key_path = f"{where}.values" if key.values is not None else f"{where}.joints.{joint.name}"
    raise MotionError(
        f"{key_path}: {name} = {q[i] * f:.6g} {unit} is outside the joint's limits "
        f"[{figure.lower[i] * f:.6g}, {figure.upper[i] * f:.6g}] {unit}"
    )
