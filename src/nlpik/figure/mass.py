"""The mass model of a figure: a point mass at each link's centre of mass.

A :class:`LinkMass` is one rigid link's mass [kg] at its centre of mass, a point fixed in the frame
of the joint that moves the link (or in the world frame).  The figure's centre of mass is then

    c(θ) = Σᵢ mᵢ (pᵢ(θ) + Rᵢ(θ) cᵢ) / Σᵢ mᵢ

over its links, with (Rᵢ, pᵢ) the world frame of link i's joint and cᵢ its centre of mass in that
frame (:mod:`nlpik.kinematics.com`).  Where the masses come from:

* URDF: each link's ``<inertial>`` (``<mass value>``, ``<origin xyz>``);
* MJCF: each body's ``<inertial>``, or the masses of its geoms (density × volume);
* the built-in humanoids: de Leva's anthropometric table (:mod:`nlpik.figure.anthropometry`).

A link that moves on its own joint but whose file gives it no mass is *undeclared*
(``declared=False``, mass 0): a centre-of-mass goal on such a figure is refused, naming the links,
because its centre of mass would silently be wrong.  Links on fixed joints without an inertial
(tool frames, sensor mounts) are frames, not bodies, and carry no entry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nlpik.errors import FigureError, choices, did_you_mean


@dataclass(frozen=True)
class LinkMass:
    """The mass of one rigid link.

    Args:
        name: the link's name (a URDF link, an MJCF body, a built-in segment); unique among the
            figure's masses.
        parent: the joint whose frame the centre of mass is fixed in, or ``None`` for the world.
        mass: [kg], finite and >= 0.
        com: the centre of mass [m] in the parent joint's frame.
        declared: False for a moving link the source file gave no mass (mass 0 stands in).
    """

    name: str
    parent: str | None
    mass: float
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    declared: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise FigureError(f"a link mass needs a non-empty name; got {self.name!r}")
        where = f"link mass {self.name!r}"
        try:
            m = float(self.mass)
        except (TypeError, ValueError):
            raise FigureError(f"{where}: mass must be a number [kg]; got {self.mass!r}") from None
        if not math.isfinite(m) or m < 0:
            raise FigureError(f"{where}: mass must be finite and >= 0 [kg]; got {self.mass!r}")
        c = np.asarray(self.com, dtype=float).reshape(-1)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise FigureError(f"{where}: com must be 3 finite numbers [m]; got {self.com!r}")
        object.__setattr__(self, "mass", m)
        object.__setattr__(self, "com", tuple(float(x) for x in c))
        object.__setattr__(self, "declared", bool(self.declared))


def check_masses(figure: str, masses: tuple[LinkMass, ...], joints: set[str]) -> None:
    """Raise :class:`FigureError` for a duplicate name or an unknown parent joint."""
    seen: set[str] = set()
    for m in masses:
        if not isinstance(m, LinkMass):
            raise FigureError(f"figure {figure!r}: masses must be LinkMass; got {type(m).__name__}")
        if m.name in seen:
            raise FigureError(f"figure {figure!r}: duplicate link mass {m.name!r}")
        seen.add(m.name)
        if m.parent is not None and m.parent not in joints:
            raise FigureError(
                f"figure {figure!r}: link mass {m.name!r} has unknown parent joint "
                f"{m.parent!r}{did_you_mean(m.parent, joints)}; valid: None (the world) or "
                f"{choices(sorted(joints))}"
            )


def undeclared(masses: tuple[LinkMass, ...]) -> list[str]:
    """Names of the moving links whose source gave no mass."""
    return [m.name for m in masses if not m.declared]


def declare_massless(masses: tuple[LinkMass, ...]) -> tuple[LinkMass, ...]:
    """The masses with every undeclared link declared massless (mass 0 on purpose)."""
    return tuple(m if m.declared else LinkMass(m.name, m.parent, 0.0, m.com, True) for m in masses)
