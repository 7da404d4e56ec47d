"""Read a MuJoCo model (MJCF XML) into a :class:`~nlpik.figure.figure.Figure`.

Mapping (MJCF → nlpik), so that FK equals MuJoCo's ``mj_kinematics``:

* each ``<body>`` is a link; a body turns by its joints in order, each about its anchor ``pos``:
  T_body = T_parent · (pos, quat) · Πₖ Trans(aₖ) Mₖ(θₖ) Trans(−aₖ).  A ``hinge`` becomes a
  one-axis revolute joint, a ``slide`` a prismatic one, a ``ball`` a ball joint (its coordinates
  a rotation vector; a ``range`` cone limit becomes the box ±range per component, at most ±π),
  each named as in the file.  A hinge's or slide's ``ref`` is folded into its origin, so θ is
  MuJoCo's ``qpos`` and the limits are the file's ``range`` (``limited``, or ``autolimits``).
* a body whose frame is not its last joint's (no joints, or an anchor off its origin) gets a fixed
  joint named after it (``<body>_body`` if a joint already has the name).
* a ``<freejoint>`` (or ``type="free"``) on a top-level body is a floating base: ``<name>_xyz``,
  three translations along the world axes, and ``<name>_rot``, a ball joint; its rest pose is the
  body's ``pos``/``quat`` (MuJoCo's ``qpos0``), and ``meta["floating_base"]`` is set.
* every body is also a site at its frame, named after it (``<body>_body`` if a ``<site>`` has the
  name); ``<site>`` elements are sites; ``<geom>`` elements are capsules and masses
  (:mod:`nlpik.figure.mjcf_geom`); ``<inertial>`` gives a body's mass (or, with
  ``inertiafromgeom`` true, or auto and no inertial, its geoms do); ``settotalmass`` rescales.
* ``<frame>`` elements place what they hold; ``<include>``, ``<compiler>`` and ``<default>``
  classes as :mod:`nlpik.figure.mjcf_xml` says.

Every other element (actuators, sensors, tendons, cameras, lights, assets, ...) is ignored, with
one summary warning naming them.  A malformed file is refused with a one-line
:class:`~nlpik.errors.FileFormatError` naming the element.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections import Counter
from pathlib import Path
from xml.etree.ElementTree import Element

import numpy as np

from nlpik.errors import FigureError, FileFormatError
from nlpik.figure.figure import Figure
from nlpik.figure.joint import Joint, Site
from nlpik.figure.mass import LinkMass
from nlpik.figure.mjcf_geom import read_geom
from nlpik.figure.mjcf_xml import (
    Compiler,
    Defaults,
    compiler_settings,
    describe,
    number,
    numbers,
    orientation,
    quat_from_z,
    read_model,
)
from nlpik.spatial.quaternion import quat_from_axis_angle, quat_multiply, quat_to_matrix
from nlpik.spatial.rotation_vector import rotvec_from_quat

JOINT_TYPES = ("hinge", "slide", "ball", "free")
_TOP = {"compiler", "default", "worldbody"}
_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def load_mjcf(path: str | Path, floating_base: bool = False) -> Figure:
    """Load a MuJoCo XML model as a figure (see the module docstring for the mapping).

    Args:
        path: the ``.xml`` file; its includes are resolved inside its folder.
        floating_base: put a model without a free joint on a free root
            (:func:`~nlpik.figure.floating.with_floating_base`).
    """
    path = Path(path)
    root = read_model(path)
    where = str(path)
    world = root.find("worldbody")
    if world is None:
        raise FileFormatError(f"{where}: no <worldbody>; an MJCF model needs one")
    builder = _Builder(where, compiler_settings(root, where), Defaults(root, where), world)
    builder.children(world, None, np.zeros(3), _IDENTITY, "main", top=True)
    ignored = Counter(el.tag for el in root if el.tag not in _TOP) + builder.ignored
    if ignored:
        listed = ", ".join(f"{t} ({n})" for t, n in sorted(ignored.items()))
        warnings.warn(
            f"{where}: ignored MJCF elements: {listed}; nlpik reads the body tree, joints, sites, "
            "geoms (as capsules) and masses",
            UserWarning,
            stacklevel=2,
        )
    figure = builder.figure(root.get("model") or path.stem)
    if floating_base:
        from nlpik.figure.floating import with_floating_base

        try:
            figure = with_floating_base(figure)
        except FigureError as exc:
            raise FileFormatError(f"{where}: {exc}") from None
    return figure


class _Builder:
    """Walks the body tree once, collecting joints, sites, capsules and masses."""

    def __init__(self, where: str, compiler: Compiler, defaults: Defaults, world: Element):
        self.where, self.compiler, self.defaults = where, compiler, defaults
        self.joints: list[Joint] = []
        self.sites: list[Site] = []
        self.shapes: list = []
        self.masses: list[LinkMass] = []
        self.ignored: Counter = Counter()
        self.skipped: Counter = Counter()
        self.floating = False
        self.body_id = 0
        self.count = Counter()
        self.body_sites: list[str] = []  # by MuJoCo body id - 1 (pre-order)
        self.mjcf_sites: list[tuple[int, str]] = []  # (body id, site): MuJoCo's site order
        self.joint_names = _names(world, ("joint", "freejoint"), where)
        self.site_names = _names(world, ("site",), where)

    def at(self, el: Element) -> str:
        return f"{self.where}: {describe(el)}"

    def name(self, el: Element, kind: str, body: str) -> str:
        self.count[kind] += 1
        return el.get("name") or f"{body}_{kind}{self.count[kind]}"

    def children(self, el, link, pos, quat, childclass, top=False, body="world", mass=None):
        """Read what ``el`` holds; (pos, quat) places it in ``link``'s frame."""
        for child in el:
            tag = child.tag
            if tag == "body":
                self.body(child, link, pos, quat, childclass, top)
            elif tag == "frame":
                p, q = _pose(child.attrib, self.compiler, self.at(child))
                cls = child.get("childclass", childclass)
                self.children(child, link, *_compose(pos, quat, p, q), cls, top, body, mass)
            elif tag == "site":
                self.site(child, link, pos, quat, childclass, body)
            elif tag == "geom":
                self.geom(child, link, pos, quat, childclass, body, mass)
            elif tag in ("joint", "freejoint", "inertial"):
                if el.tag == "frame":
                    raise FileFormatError(f"{self.at(child)} inside a <frame>; put it in the body")
            else:
                self.ignored[tag] += 1

    def body(self, el, link, pos, quat, childclass, top):
        at = self.at(el)
        parent_id = self.body_id
        self.count["body"] += 1
        name = el.get("name") or f"body{self.count['body']}"
        cls = el.get("childclass", childclass)
        p, q = _compose(pos, quat, *_pose(el.attrib, self.compiler, at))
        specs = [c for c in el if c.tag in ("joint", "freejoint")]
        if any(_joint_type(s, self.defaults, cls, self.at(s)) == "free" for s in specs):
            if len(specs) != 1 or not top:
                raise FileFormatError(
                    f"{at}: a free joint must be the only joint of a body of the worldbody"
                )
            link, p, q = self.free(specs[0], p, q)
        else:
            for spec in specs:
                link, p, q = self.joint(spec, link, p, q, cls)
        if specs and np.allclose(p, 0.0, atol=0.0) and np.array_equal(q, _IDENTITY):
            frame = link
        else:
            frame = name if name not in self.joint_names else f"{name}_body"
            self.joints.append(Joint(frame, link, "fixed", (), tuple(p), tuple(q)))
        site = name if name not in self.site_names else f"{name}_body"
        self.sites.append(Site(site, frame))
        self.body_sites.append(site)
        self.body_id = self.count["body"]
        mass = self.body_mass(el, name, frame, cls)
        self.children(el, frame, np.zeros(3), _IDENTITY, cls, False, name, mass)
        self.body_id = parent_id
        if mass is not None:
            self.masses.append(mass.finish())

    def free(self, spec, p, q):
        name = spec.get("name") or "root"
        t, r = f"{name}_xyz", f"{name}_rot"
        axes = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        self.joints.append(Joint(t, None, "prismatic", axes, rest=tuple(p)))
        rest = tuple(float(x) for x in rotvec_from_quat(q))
        self.joints.append(Joint(r, t, "ball", (), rest=rest))
        self.floating = True
        return r, np.zeros(3), _IDENTITY

    def joint(self, spec, link, p, q, cls):
        at = self.at(spec)
        attrs = self.defaults.element(spec, cls, at)
        jtype = _joint_type(spec, self.defaults, cls, at)
        name = spec.get("name") or f"{link}_joint{self.count['joint'] + 1}"
        self.count["joint"] += 1
        anchor = numbers(attrs.get("pos"), "pos", at, 3, np.zeros(3))
        axis = numbers(attrs.get("axis"), "axis", at, 3, np.array([0.0, 0.0, 1.0]))
        if jtype != "ball" and np.linalg.norm(axis) < 1e-12:
            raise FileFormatError(f"{at}: axis is zero")
        scale = self.compiler.angle if jtype == "hinge" else 1.0
        ref = number(attrs.get("ref", "0"), "ref", at) * scale
        lo, hi = _limits(attrs, jtype, scale, self.compiler, at)
        origin_p, origin_q = _compose(p, q, anchor if jtype != "slide" else np.zeros(3), _IDENTITY)
        if jtype == "hinge":
            origin_q = quat_multiply(origin_q, quat_from_axis_angle(axis, -ref))
        elif jtype == "slide":
            origin_p = origin_p + quat_to_matrix(origin_q) @ (-ref * axis / np.linalg.norm(axis))
        kind = {"hinge": "revolute", "slide": "prismatic", "ball": "ball"}[jtype]
        axes = () if jtype == "ball" else (tuple(axis),)
        span = (-math.inf, math.inf) if lo is None else (lo[0], hi[0])
        rest = None if jtype == "ball" else (float(np.clip(ref, *span)),)
        try:
            self.joints.append(
                Joint(name, link, kind, axes, tuple(origin_p), tuple(origin_q), lo, hi, rest)
            )
        except FigureError as exc:
            raise FileFormatError(f"{at}: {exc}") from None
        back = np.zeros(3) if jtype == "slide" else -anchor
        return name, back, _IDENTITY

    def site(self, el, link, pos, quat, childclass, body):
        at = self.at(el)
        attrs = self.defaults.element(el, childclass, at)
        if "fromto" in attrs:
            ft = numbers(attrs["fromto"], "fromto", at, 6)
            d = ft[:3] - ft[3:]  # MuJoCo's z axis points from the second point to the first
            p, q = (ft[:3] + ft[3:]) / 2, quat_from_z(d / max(np.linalg.norm(d), 1e-300))
        else:
            p, q = _pose(attrs, self.compiler, at)
        p, q = _compose(pos, quat, p, q)
        self.sites.append(Site(self.name(el, "site", body), link, tuple(p), tuple(q)))
        self.mjcf_sites.append((self.body_id, self.sites[-1].name))

    def geom(self, el, link, pos, quat, childclass, body, mass):
        at = self.at(el)
        attrs = self.defaults.element(el, childclass, at)
        g = read_geom(
            attrs, self.name(el, "geom", body), link, pos, quat_to_matrix(quat), self.compiler, at
        )
        if g.capsule is not None:
            self.shapes.append(g.capsule)
        elif g.skipped not in ("visual", "plane"):
            self.skipped[g.skipped] += 1
        if mass is not None and body != "world":
            mass.add(g.mass, g.center)

    def body_mass(self, el, name, frame, cls):
        inertial = el.find("inertial")
        mode = self.compiler.inertiafromgeom
        if inertial is not None and mode != "true":
            at = self.at(inertial)
            m = number(inertial.get("mass", ""), "mass", at) if inertial.get("mass") else None
            if m is None or m < 0:
                raise FileFormatError(f"{at}: needs mass >= 0 [kg]")
            com = numbers(inertial.get("pos"), "pos", at, 3, np.zeros(3))
            self.masses.append(LinkMass(name, frame, m, tuple(com)))
            return None
        return _MassSum(name, frame) if mode != "false" else None

    def figure(self, name: str) -> Figure:
        masses = self.masses
        total = self.compiler.settotalmass
        if total is not None and sum(m.mass for m in masses) > 0:
            k = total / sum(m.mass for m in masses)
            masses = [dataclasses.replace(m, mass=m.mass * k) for m in masses]
        meta = {
            "source": self.where,
            "format": "mjcf",
            "mjcf_bodies": list(self.body_sites),
            "mjcf_sites": [name for _, name in sorted(self.mjcf_sites, key=lambda t: t[0])],
        }
        if self.floating:
            meta["floating_base"] = True
        if self.skipped:
            meta["geoms_without_capsule"] = dict(self.skipped)
        try:
            return Figure(
                name,
                tuple(self.joints),
                tuple(self.sites),
                meta=meta,
                masses=tuple(masses),
                shapes=tuple(self.shapes),
            )
        except FigureError as exc:
            raise FileFormatError(f"{self.where}: {exc}") from None


class _MassSum:
    """A body's mass from its geoms: Σ mass, mass-weighted centre; unknown if any is unknown."""

    def __init__(self, name: str, frame: str) -> None:
        self.name, self.frame = name, frame
        self.mass, self.moment, self.known = 0.0, np.zeros(3), True

    def add(self, mass: float | None, center: np.ndarray) -> None:
        if mass is None:
            self.known = False
            return
        self.mass += mass
        self.moment = self.moment + mass * center

    def finish(self) -> LinkMass:
        com = self.moment / self.mass if self.mass > 0 else np.zeros(3)
        return LinkMass(self.name, self.frame, self.mass, tuple(com), declared=self.known)


def _names(world: Element, tags: tuple[str, ...], where: str) -> set[str]:
    names: set[str] = set()
    for el in world.iter():
        if el.tag in tags and el.get("name"):
            if el.get("name") in names:
                raise FileFormatError(f"{where}: {describe(el)} is defined twice")
            names.add(el.get("name"))
    return names


def _joint_type(el: Element, defaults: Defaults, cls: str, at: str) -> str:
    if el.tag == "freejoint":
        return "free"
    jtype = defaults.element(el, cls, at).get("type", "hinge")
    if jtype not in JOINT_TYPES:
        raise FileFormatError(f"{at}: type={jtype!r}; valid joint types: {', '.join(JOINT_TYPES)}")
    return jtype


def _limits(attrs: dict, jtype: str, scale: float, compiler: Compiler, at: str):
    limited = attrs.get("limited", "auto")
    if limited not in ("true", "false", "auto"):
        raise FileFormatError(f"{at}: limited={limited!r}; valid: true, false, auto")
    on = limited == "true" or (limited == "auto" and compiler.autolimits and "range" in attrs)
    if not on:
        return None, None
    lo, hi = numbers(attrs.get("range"), "range", at, 2, np.zeros(2)) * scale
    if lo > hi:
        raise FileFormatError(f"{at}: range lower {lo} > upper {hi}")
    if jtype == "ball":
        a = min(hi, math.pi)
        return (-a,) * 3, (a,) * 3
    return (lo,), (hi,)


def _pose(attrs: dict, compiler: Compiler, at: str) -> tuple[np.ndarray, np.ndarray]:
    return numbers(attrs.get("pos"), "pos", at, 3, np.zeros(3)), orientation(attrs, compiler, at)


def _compose(p1, q1, p2, q2) -> tuple[np.ndarray, np.ndarray]:
    """(p1, q1) ∘ (p2, q2): the second frame given in the first."""
    return p1 + quat_to_matrix(q1) @ p2, quat_multiply(q1, q2)
