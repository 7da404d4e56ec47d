"""Joints and sites: the parts a figure's tree is made of.

A joint has 0–3 degrees of freedom.  A revolute joint with several axes turns about them in
order at one point (a 3-DoF shoulder as three consecutive axes, as the Jack figure models it);
a prismatic joint slides along its axes; a fixed joint (no axes) is a rigid offset.  A ``ball``
joint turns freely about its origin: its three coordinates are a rotation vector v in the joint
frame, R = exp([v]×), which has no gimbal lock (the Euler angles of a 3-axis revolute joint lock
where two of its axes line up); its default limits are ±π per component, a box that holds a
vector of every rotation and stays inside |v| < 2π, where the map is regular.  The joint's frame,
after its motion, is the frame of the link it moves.  Frames: ``T_parent_joint = (origin_xyz,
origin_quat)`` places the joint in its parent's frame before motion.  Units: metres, radians.

A one-axis revolute or prismatic joint may *mimic* another one-coordinate joint (URDF's
``<mimic>``): its coordinate is ``multiplier · θ_source + offset`` and it adds no entry to the
figure's joint vector (see :class:`~nlpik.figure.figure.Figure`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from nlpik.errors import FigureError

JointType = Literal["revolute", "prismatic", "ball", "fixed"]
JOINT_TYPES: tuple[str, ...] = ("revolute", "prismatic", "ball", "fixed")
#: The axes of a ball joint: its rotation vector's components in the joint frame.
BALL_AXES: tuple[tuple[float, float, float], ...] = (
    (1.0, 0.0, 0.0),
    (0.0, 1.0, 0.0),
    (0.0, 0.0, 1.0),
)
#: Default per-component limit [rad] of a ball joint's rotation vector.
BALL_LIMIT = math.pi


def _vec(value, n: int, what: str) -> tuple[float, ...]:
    try:
        a = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise FigureError(f"{what} must be {n} numbers; got {value!r}") from exc
    if a.shape != (n,):
        raise FigureError(f"{what} must have {n} numbers; got {a.size}")
    if not np.all(np.isfinite(a)):
        raise FigureError(f"{what} must be finite; got {a.tolist()}")
    return tuple(float(x) for x in a)


def _per_axis(value, k: int, what: str) -> tuple[float, ...]:
    """One number per axis: a scalar is repeated, a sequence must have k entries (inf allowed)."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise FigureError(f"{what} must be a number or {k} numbers; got {value!r}") from exc
    if a.ndim > 1 or (a.ndim == 1 and a.size not in (1, k)):
        raise FigureError(f"{what} must be a number or {k} numbers (one per axis); got {a.size}")
    return tuple(float(x) for x in np.broadcast_to(a.reshape(-1), (k,)))


def _unit_quat(value, what: str) -> tuple[float, ...]:
    q = np.asarray(_vec(value, 4, what))
    n = np.linalg.norm(q)
    if abs(n - 1.0) <= 4 * np.finfo(float).eps:
        # already unit: keep the bits, so save/load round-trips exactly
        return tuple(float(x) for x in q)
    if n < 1e-9:
        raise FigureError(f"{what} is a zero quaternion; a rotation needs a non-zero (w, x, y, z)")
    q = q / n
    return tuple(float(x) for x in q)


@dataclass(frozen=True)
class Joint:
    """One joint of a figure.

    Args:
        name: unique among the figure's joints (a site may have the same name); also names the
            link the joint moves.
        parent: name of the parent joint, or ``None`` for a joint attached to the world.
        type: ``"revolute"``, ``"prismatic"``, ``"ball"`` or ``"fixed"``.
        axes: ``(k, 3)`` unit axes in the joint frame, k = 1..3 (0 for fixed; a ball joint's are
            x, y, z, the components of its rotation vector, and it takes no others).
        origin_xyz: translation [m] of the joint frame in the parent frame.
        origin_quat: rotation (w, x, y, z) of the joint frame in the parent frame.
        lower, upper: per-axis limits [rad or m]; ``-inf``/``inf`` for none (a ball joint: ±π).
        rest: per-axis rest value, inside the limits.
        mimic: ``(source joint, multiplier, offset)``: this one-axis joint's coordinate is
            multiplier · θ_source + offset [rad or m] instead of a free one; ``None``: free.
    """

    name: str
    parent: str | None
    type: JointType = "revolute"
    axes: tuple[tuple[float, float, float], ...] = ((0.0, 0.0, 1.0),)
    origin_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    origin_quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    lower: tuple[float, ...] = field(default=None)  # type: ignore[assignment]
    upper: tuple[float, ...] = field(default=None)  # type: ignore[assignment]
    rest: tuple[float, ...] = field(default=None)  # type: ignore[assignment]
    mimic: tuple[str, float, float] | None = None

    def __post_init__(self) -> None:
        where = f"joint {self.name!r}"
        if not isinstance(self.name, str) or not self.name:
            raise FigureError(f"a joint name must be a non-empty string; got {self.name!r}")
        if self.type not in JOINT_TYPES:
            raise FigureError(
                f"{where}: unknown type {self.type!r}; valid types: {', '.join(JOINT_TYPES)}"
            )
        if self.type == "ball":
            given = np.asarray(self.axes, dtype=float).reshape(-1, 3) if len(self.axes) else None
            if given is not None and not (
                np.array_equal(given, [[0.0, 0.0, 1.0]]) or np.array_equal(given, np.eye(3))
            ):
                raise FigureError(
                    f"{where}: a ball joint takes no axes (its coordinates are a "
                    "rotation vector in the joint frame); orient the joint with "
                    "origin_quat instead"
                )
            object.__setattr__(self, "axes", BALL_AXES)
            if self.lower is None:
                object.__setattr__(self, "lower", (-BALL_LIMIT,) * 3)
            if self.upper is None:
                object.__setattr__(self, "upper", (BALL_LIMIT,) * 3)
        if self.type == "fixed" or not len(self.axes):
            axes = np.zeros((0, 3))
        else:
            try:
                axes = np.asarray(self.axes, dtype=float).reshape(-1, 3)
            except (TypeError, ValueError) as exc:
                raise FigureError(
                    f"{where}: axes must be 3-vectors (k, 3); got {self.axes!r}"
                ) from exc
        if self.type != "fixed" and not 1 <= len(axes) <= 3:
            raise FigureError(f"{where}: a {self.type} joint has 1 to 3 axes; got {len(axes)}")
        if not np.all(np.isfinite(axes)):
            raise FigureError(f"{where}: axes must be finite; got {axes.tolist()}")
        norms = np.linalg.norm(axes, axis=1)
        for i, n in enumerate(norms):
            if n < 1e-9:
                raise FigureError(
                    f"{where}: axis {i} is zero; give a non-zero direction such as (0, 0, 1)"
                )
        unit = np.abs(norms - 1.0) <= 4 * np.finfo(float).eps
        axes = np.where(unit[:, None], axes, axes / norms[:, None]) if len(axes) else axes
        k = len(axes)
        object.__setattr__(self, "axes", tuple(tuple(float(x) for x in a) for a in axes))
        object.__setattr__(self, "origin_xyz", _vec(self.origin_xyz, 3, f"{where}: origin_xyz"))
        object.__setattr__(
            self, "origin_quat", _unit_quat(self.origin_quat, f"{where}: origin_quat")
        )
        lower = (-np.inf,) * k if self.lower is None else self.lower
        upper = (np.inf,) * k if self.upper is None else self.upper
        lower = _per_axis(lower, k, f"{where}: lower")
        upper = _per_axis(upper, k, f"{where}: upper")
        for i, (lo, hi) in enumerate(zip(lower, upper, strict=True)):
            if np.isnan(lo) or np.isnan(hi):
                raise FigureError(f"{where}: limit {i} is NaN")
            if lo > hi:
                raise FigureError(
                    f"{where}: lower limit {lo} > upper limit {hi} on axis {i}; need lower <= upper"
                )
        if self.rest is None:
            rest = tuple(float(np.clip(0.0, lo, hi)) for lo, hi in zip(lower, upper, strict=True))
        else:
            rest = _per_axis(self.rest, k, f"{where}: rest")
        for i, (r, lo, hi) in enumerate(zip(rest, lower, upper, strict=True)):
            if not np.isfinite(r) or not lo <= r <= hi:
                raise FigureError(f"{where}: rest value {r} on axis {i} is outside [{lo}, {hi}]")
        if self.type == "ball":
            far = [max(abs(lo), abs(hi)) for lo, hi in zip(lower, upper, strict=True)]
            corner = math.hypot(*far)
            if not corner < 2 * math.pi:
                raise FigureError(
                    f"{where}: a ball joint's limits must keep its rotation "
                    "vector inside |v| < 2π, where it is regular; the farthest "
                    f"corner of the box has |v| = {corner:.4g} (±π per component, "
                    "the default, holds every rotation)"
                )
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        object.__setattr__(self, "rest", rest)
        if self.mimic is not None:
            object.__setattr__(self, "mimic", _mimic(self, where))

    @property
    def dof(self) -> int:
        """Number of coordinates of its motion (axes).

        A mimic joint's one is not free (see :attr:`~nlpik.figure.figure.Figure.dof`).
        """
        return len(self.axes)

    @property
    def dof_names(self) -> tuple[str, ...]:
        """Names of the joint's coordinates: the joint name, or ``name[i]`` for several axes."""
        if self.dof == 1:
            return (self.name,)
        return tuple(f"{self.name}[{i}]" for i in range(self.dof))


def _mimic(joint: Joint, where: str) -> tuple[str, float, float]:
    """A checked ``(source, multiplier, offset)``."""
    m = joint.mimic
    if not (isinstance(m, (tuple, list)) and len(m) == 3 and isinstance(m[0], str) and m[0]):
        raise FigureError(
            f"{where}: mimic must be (source joint name, multiplier, offset); got {m!r}"
        )
    if joint.type not in ("revolute", "prismatic") or joint.dof != 1:
        raise FigureError(
            f"{where}: only a one-axis revolute or prismatic joint can mimic "
            f"another; this is a {joint.dof}-axis {joint.type} joint"
        )
    if m[0] == joint.name:
        raise FigureError(f"{where}: a joint cannot mimic itself")
    try:
        factor, offset = float(m[1]), float(m[2])
    except (TypeError, ValueError):
        raise FigureError(
            f"{where}: mimic multiplier and offset must be numbers; got {m[1]!r}, {m[2]!r}"
        ) from None
    if not (math.isfinite(factor) and math.isfinite(offset)):
        raise FigureError(
            f"{where}: mimic multiplier and offset must be finite; got {factor}, {offset}"
        )
    return (m[0], factor, offset)


@dataclass(frozen=True)
class Site:
    """A named frame fixed to a link: an end effector (hand, eye, tool centre point).

    Args:
        name: unique among the sites (a joint may have the same name).
        parent: the joint (link) it is fixed to, or ``None`` for the world.
        xyz: translation [m] in the link frame.
        quat: rotation (w, x, y, z) in the link frame.
    """

    name: str
    parent: str | None
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise FigureError(f"a site name must be a non-empty string; got {self.name!r}")
        object.__setattr__(self, "xyz", _vec(self.xyz, 3, f"site {self.name!r}: xyz"))
        object.__setattr__(self, "quat", _unit_quat(self.quat, f"site {self.name!r}: quat"))


def revolute(
    name: str,
    parent: str | None,
    axes="z",
    xyz=(0, 0, 0),
    quat=(1, 0, 0, 0),
    lower=None,
    upper=None,
    rest=None,
) -> Joint:
    """Shorthand for a revolute joint; ``axes`` may be letters such as ``"zxy"`` or vectors."""
    return Joint(name, parent, "revolute", _axes(axes), xyz, quat, lower, upper, rest)


def prismatic(
    name: str,
    parent: str | None,
    axes="z",
    xyz=(0, 0, 0),
    quat=(1, 0, 0, 0),
    lower=None,
    upper=None,
    rest=None,
) -> Joint:
    """Shorthand for a prismatic joint; ``axes`` as for :func:`revolute`."""
    return Joint(name, parent, "prismatic", _axes(axes), xyz, quat, lower, upper, rest)


def ball(
    name: str,
    parent: str | None,
    xyz=(0, 0, 0),
    quat=(1, 0, 0, 0),
    lower=None,
    upper=None,
    rest=None,
) -> Joint:
    """A ball joint: three coordinates, the rotation vector v of R = exp([v]×).

    v is in the joint frame; limits are per component, default ±π.
    """
    return Joint(name, parent, "ball", (), xyz, quat, lower, upper, rest)


def fixed(name: str, parent: str | None, xyz=(0, 0, 0), quat=(1, 0, 0, 0)) -> Joint:
    """A rigid offset with no degrees of freedom."""
    return Joint(name, parent, "fixed", (), xyz, quat)


_LETTER_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def _axes(axes) -> tuple:
    if isinstance(axes, str):
        try:
            return tuple(_LETTER_AXES[c] for c in axes.lower())
        except KeyError as exc:
            raise FigureError(f"axis letters must be x, y or z; got {axes!r}") from exc
    a = np.asarray(axes, dtype=float)
    return tuple(map(tuple, a.reshape(-1, 3)))
