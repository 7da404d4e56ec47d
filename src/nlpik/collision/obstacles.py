"""Obstacles in the world: spheres, capsules, boxes and half-spaces that a figure keeps clear of.

An :class:`Obstacle` is a shape and its numbers, packed so that they can be NLP parameters (an
obstacle moved needs no rebuild):

========== ======================================= =====================================
shape      numbers                                 inline (``--obstacle``)
========== ======================================= =====================================
sphere     centre (3), radius                      ``sphere:x,y,z:r``
capsule    end a (3), end b (3), radius            ``capsule:x,y,z:x,y,z:r``
box        centre (3), half-extents (3), quat (4)  ``box:x,y,z:hx,hy,hz[:qw,qx,qy,qz]``
halfspace  unit normal n (3), offset o             ``halfspace:nx,ny,nz:o``
========== ======================================= =====================================

A half-space is the solid {x : n·x ≤ o} (``halfspace:0,0,1:0`` is the floor below z = 0).  TOML:
``{ shape = "sphere", center = [x, y, z], radius = r }``,
``{ shape = "capsule", a = [...], b = [...], radius = r }``,
``{ shape = "box", center = [...], half_extents = [...], quat = [...] }``,
``{ shape = "halfspace", normal = [...], offset = o }``.  A negative radius or half-extent, a zero
normal or quaternion is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from nlpik.collision.distance import capsule_box, capsule_capsule, capsule_halfspace
from nlpik.errors import GoalError, choices
from nlpik.spatial.quaternion import quat_to_matrix
from nlpik.spatial.symbolic import quat_to_matrix_sym

#: shape → (its numbers in order, with their lengths).
OBSTACLE_SHAPES: dict[str, tuple[tuple[str, int], ...]] = {
    "sphere": (("center", 3), ("radius", 1)),
    "capsule": (("a", 3), ("b", 3), ("radius", 1)),
    "box": (("center", 3), ("half_extents", 3), ("quat", 4)),
    "halfspace": (("normal", 3), ("offset", 1)),
}
_DEFAULTS = {("box", "quat"): (1.0, 0.0, 0.0, 0.0)}


@dataclass(frozen=True)
class Obstacle:
    """One obstacle: ``shape`` (a key of :data:`OBSTACLE_SHAPES`) and its packed ``values``."""

    shape: str
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        if self.shape not in OBSTACLE_SHAPES:
            raise GoalError(
                f"obstacle shape {self.shape!r} is unknown; valid: {choices(OBSTACLE_SHAPES)}"
            )
        v = np.asarray(self.values, dtype=float).reshape(-1)
        n = sum(k for _, k in OBSTACLE_SHAPES[self.shape])
        if v.size != n or not np.all(np.isfinite(v)):
            raise GoalError(f"{self.shape} obstacle: needs {n} finite numbers; got {self.values!r}")
        parts = self.parts(v)
        if "radius" in parts and parts["radius"][0] < 0:
            raise GoalError(
                f"{self.shape} obstacle: radius must be >= 0 [m]; got {parts['radius'][0]}"
            )
        if self.shape == "box":
            if np.any(np.asarray(parts["half_extents"]) < 0):
                raise GoalError(
                    f"box obstacle: half_extents must be >= 0 [m]; got {parts['half_extents']}"
                )
            v[6:10] = _unit(parts["quat"], "box obstacle: quat")
        if self.shape == "halfspace":
            v[0:3] = _unit(parts["normal"], "halfspace obstacle: normal")
        object.__setattr__(self, "values", tuple(float(x) for x in v))

    @staticmethod
    def layout(shape: str) -> tuple[tuple[str, int], ...]:
        """(name, length) of the numbers of ``shape``."""
        return OBSTACLE_SHAPES[shape]

    def parts(self, v=None) -> dict[str, tuple[float, ...]]:
        """The numbers by name."""
        v = np.asarray(self.values if v is None else v, dtype=float)
        out, k = {}, 0
        for name, n in OBSTACLE_SHAPES[self.shape]:
            out[name] = tuple(float(x) for x in v[k : k + n])
            k += n
        return out

    @classmethod
    def from_table(cls, table: dict, where: str = "obstacle") -> Obstacle:
        """From ``{shape = "...", <its numbers by name>}``."""
        if not isinstance(table, dict) or table.get("shape") not in OBSTACLE_SHAPES:
            got = table.get("shape") if isinstance(table, dict) else table
            raise GoalError(f"{where}: shape {got!r} is unknown; valid: {choices(OBSTACLE_SHAPES)}")
        shape = table["shape"]
        keys = [name for name, _ in OBSTACLE_SHAPES[shape]]
        extra = sorted(set(table) - {"shape", *keys})
        if extra:
            raise GoalError(f"{where}: unknown key(s) {extra} for a {shape}; valid: {keys}")
        values = []
        for name, n in OBSTACLE_SHAPES[shape]:
            value = table.get(name, _DEFAULTS.get((shape, name)))
            if value is None:
                raise GoalError(f"{where}: a {shape} needs {name!r} ({n} numbers)")
            arr = np.atleast_1d(np.asarray(value, dtype=float))
            if arr.size != n:
                raise GoalError(f"{where}: {shape} {name} needs {n} numbers; got {value!r}")
            values += arr.tolist()
        try:
            return cls(shape, tuple(values))
        except GoalError as exc:
            raise GoalError(f"{where}: {exc}") from None

    def to_table(self) -> dict:
        """The TOML table."""
        parts = self.parts()
        return {
            "shape": self.shape,
            **{k: list(v) if len(v) > 1 else v[0] for k, v in parts.items()},
        }

    def distance(self, v, a, b, r, ops):
        """Signed distance [m] of the capsule (a b, r) from this obstacle with numbers ``v``
        (SX parameters or numpy); a, b world points."""
        if self.shape == "halfspace":
            return capsule_halfspace(a, b, r, v[0:3], v[3], ops)
        if self.shape == "sphere":
            return capsule_capsule(a, b, r, v[0:3], v[0:3], v[3], ops)
        if self.shape == "capsule":
            return capsule_capsule(a, b, r, v[0:3], v[3:6], v[6], ops)
        return capsule_box(a, b, r, v[0:3], _matrix(v[6:10], ops), [v[3], v[4], v[5]], ops)


def obstacle_from_inline(spec: str) -> Obstacle:
    """An obstacle from ``shape:numbers:numbers...`` (see the module docstring)."""
    parts = spec.strip().split(":")
    shape = parts[0]
    if shape not in OBSTACLE_SHAPES:
        raise GoalError(
            f"obstacle {spec!r}: unknown shape {shape!r}; forms: "
            "sphere:x,y,z:r; capsule:x,y,z:x,y,z:r; box:x,y,z:hx,hy,hz[:qw,qx,qy,qz]; "
            "halfspace:nx,ny,nz:offset"
        )
    layout = OBSTACLE_SHAPES[shape]
    groups = parts[1:]
    if shape == "box" and len(groups) == 2:
        groups.append("1,0,0,0")
    if len(groups) != len(layout):
        raise GoalError(f"obstacle {spec!r}: a {shape} takes {len(layout)} number groups")
    values = []
    for text, (name, n) in zip(groups, layout, strict=True):
        try:
            nums = [float(x) for x in text.split(",")]
        except ValueError:
            raise GoalError(f"obstacle {spec!r}: {name} must be numbers; got {text!r}") from None
        if len(nums) != n or not all(math.isfinite(x) for x in nums):
            raise GoalError(f"obstacle {spec!r}: {name} needs {n} finite numbers; got {text!r}")
        values += nums
    try:
        return Obstacle(shape, tuple(values))
    except GoalError as exc:
        raise GoalError(f"obstacle {spec!r}: {exc}") from None


def _unit(v, what: str) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    n = np.linalg.norm(a)
    if n < 1e-12:
        raise GoalError(f"{what} must be non-zero; got {list(v)}")
    return a if abs(n - 1.0) <= 1e-15 else a / n


def _matrix(quat, ops):
    """The rotation matrix of a unit quaternion (w, x, y, z), SX or numpy."""
    if isinstance(quat, (ca.SX, ca.MX)):
        return quat_to_matrix_sym(quat)
    return quat_to_matrix(np.asarray(quat, dtype=float))
