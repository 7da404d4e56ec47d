"""Reading MJCF (MuJoCo XML): includes, the compiler settings, default classes, frames.

What :mod:`nlpik.figure.mjcf` builds a figure from, following MuJoCo's XML reference:

* ``<include file>`` is replaced by the children of the included file's ``<mujoco>`` root,
  resolved against the main file's folder; an include that loops back to a file on its own chain,
  or whose path leaves that folder, is refused.
* ``<compiler>``: ``angle`` (degree, MuJoCo's default, or radian) scales hinge ranges and refs,
  ball ranges, ``euler`` and ``axisangle``; ``eulerseq`` (default ``xyz``) orders the Euler
  rotations, lower-case letters about the rotating axes (intrinsic), upper-case about the fixed
  ones (extrinsic); ``autolimits``, ``inertiafromgeom``, ``settotalmass`` as MuJoCo uses them.
* ``<default>`` classes: nested classes inherit their parent's defaults per element type; an
  element takes its ``class`` attribute's defaults, else its body's ``childclass`` (inherited
  down the tree), else the top-level class ``main``.
* a frame's orientation is one of ``quat`` (w, x, y, z), ``axisangle``, ``euler``, ``xyaxes`` or
  ``zaxis``; two at once are refused.

Errors are :class:`~nlpik.errors.FileFormatError`, one line naming the file and the element.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from xml.etree.ElementTree import Element, ParseError

import defusedxml.ElementTree as SafeET
import numpy as np
from defusedxml import DefusedXmlException

from nlpik.errors import FileFormatError, choices
from nlpik.spatial.quaternion import quat_from_axis_angle, quat_from_matrix, quat_multiply

ORIENTATIONS = ("quat", "axisangle", "euler", "xyaxes", "zaxis")


def describe(el: Element) -> str:
    """``<tag name="...">`` (or ``<tag>``) for messages."""
    name = el.get("name")
    return f'<{el.tag} name="{name}">' if name else f"<{el.tag}>"


def parse_file(path: Path, what: str) -> Element:
    """The root element of an XML file, refused with one line if missing or malformed."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileFormatError(f"{path}: no such {what}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FileFormatError(f"{path}: cannot read {what} ({exc})") from None
    try:
        root = SafeET.fromstring(text)
    except ParseError as exc:
        raise FileFormatError(f"{path}: not well-formed XML ({exc})") from None
    except DefusedXmlException as exc:
        raise FileFormatError(f"{path}: refused unsafe XML ({type(exc).__name__})") from None
    if root.tag != "mujoco":
        raise FileFormatError(
            f"{path}: the root element is <{root.tag}>; an MJCF file has <mujoco> at its root"
        )
    return root


def read_model(path: Path) -> Element:
    """The ``<mujoco>`` root of ``path`` with every ``<include>`` expanded."""
    root = parse_file(path, "MJCF file")
    folder = path.resolve().parent
    _expand(root, folder, [path.resolve()])
    return root


def _expand(el: Element, folder: Path, chain: list[Path]) -> None:
    i = 0
    while i < len(el):
        child = el[i]
        if child.tag != "include":
            _expand(child, folder, chain)
            i += 1
            continue
        name = child.get("file")
        at = f"{chain[-1]}: <include file={name!r}>"
        if not name:
            raise FileFormatError(f"{chain[-1]}: <include> has no file attribute")
        target = (folder / name).resolve()
        if not target.is_relative_to(folder):
            raise FileFormatError(
                f"{at} points outside the model's folder {folder}; includes must stay inside it"
            )
        if target in chain:
            loop = " -> ".join(p.name for p in [*chain[chain.index(target) :], target])
            raise FileFormatError(f"{at} loops back: {loop}")
        included = parse_file(target, "included MJCF file")
        _expand(included, folder, [*chain, target])
        el.remove(child)
        for k, sub in enumerate(list(included)):
            el.insert(i + k, sub)
        i += len(included)


@dataclass(frozen=True)
class Compiler:
    """The ``<compiler>`` settings the kinematics and masses depend on."""

    angle: float = math.pi / 180  # radians per unit of the file's angles (degree by default)
    eulerseq: str = "xyz"
    autolimits: bool = True
    inertiafromgeom: str = "auto"
    settotalmass: float | None = None


def compiler_settings(root: Element, where: str) -> Compiler:
    """The merged ``<compiler>`` elements of the model (MuJoCo's defaults where unset)."""
    attrs: dict[str, str] = {}
    for el in root.iter("compiler"):
        attrs.update(el.attrib)
    at = f"{where}: <compiler>"
    angle = attrs.get("angle", "degree")
    if angle not in ("degree", "radian"):
        raise FileFormatError(f"{at}: angle={angle!r}; valid: 'degree', 'radian'")
    seq = attrs.get("eulerseq", "xyz")
    if len(seq) != 3 or any(c not in "xyzXYZ" for c in seq):
        raise FileFormatError(f"{at}: eulerseq={seq!r}; give 3 letters of x, y, z, X, Y, Z")
    if attrs.get("coordinate", "local") != "local":
        raise FileFormatError(f"{at}: coordinate={attrs['coordinate']!r}; only 'local' is read")
    inertia = attrs.get("inertiafromgeom", "auto")
    if inertia not in ("auto", "true", "false"):
        raise FileFormatError(f"{at}: inertiafromgeom={inertia!r}; valid: auto, true, false")
    total = attrs.get("settotalmass")
    total_mass = None if total is None else number(total, "settotalmass", at)
    return Compiler(
        angle=1.0 if angle == "radian" else math.pi / 180,
        eulerseq=seq,
        autolimits=attrs.get("autolimits", "true") == "true",
        inertiafromgeom=inertia,
        settotalmass=total_mass if total_mass is not None and total_mass > 0 else None,
    )


class Defaults:
    """The default classes: ``attrs(tag, cls)`` is what class ``cls`` gives element type ``tag``."""

    def __init__(self, root: Element, where: str) -> None:
        self.parent: dict[str, str | None] = {}
        self.own: dict[str, dict[str, dict[str, str]]] = {}
        for top in root.findall("default"):
            self._read(top, None, where)
        self.own.setdefault("main", {})
        self.parent.setdefault("main", None)

    def _read(self, el: Element, parent: str | None, where: str) -> None:
        name = el.get("class", "main" if parent is None else None)
        if name is None:
            raise FileFormatError(f"{where}: a nested <default> has no class attribute")
        if name in self.own and parent is not None:
            raise FileFormatError(f"{where}: <default class={name!r}> is defined twice")
        self.parent[name] = parent
        self.own.setdefault(name, {})
        for child in el:
            if child.tag == "default":
                self._read(child, name, where)
            else:
                self.own[name].setdefault(child.tag, {}).update(child.attrib)

    def attrs(self, tag: str, cls: str, at: str) -> dict[str, str]:
        """The defaults of ``tag`` in class ``cls`` and its ancestors (nearest wins)."""
        if cls not in self.own:
            raise FileFormatError(
                f"{at}: unknown default class {cls!r}; defined classes: {choices(self.own)}"
            )
        chain = []
        c: str | None = cls
        while c is not None:
            chain.append(c)
            c = self.parent[c]
        out: dict[str, str] = {}
        for c in reversed(chain):
            out.update(self.own[c].get(tag, {}))
        return out

    def element(self, el: Element, childclass: str, at: str) -> dict[str, str]:
        """An element's attributes over the defaults of its class (its own, else ``childclass``)."""
        return {**self.attrs(el.tag, el.get("class", childclass), at), **el.attrib}


def number(text: str, key: str, at: str) -> float:
    """One finite number of attribute ``key``."""
    return numbers(text, key, at, 1)[0]


def numbers(text: str | None, key: str, at: str, n: int | tuple[int, ...], default=None):
    """Attribute ``key``'s numbers: ``n`` of them (or any count in the tuple ``n``), finite."""
    if text is None:
        if default is None:
            raise FileFormatError(f"{at}: missing attribute {key}")
        return default
    try:
        values = np.array([float(x) for x in text.split()])
    except ValueError:
        raise FileFormatError(f'{at}: {key}="{text}" is not a list of numbers') from None
    counts = (n,) if isinstance(n, int) else n
    if len(values) not in counts:
        want = " or ".join(str(c) for c in counts)
        raise FileFormatError(f'{at}: {key}="{text}" has {len(values)} numbers; expected {want}')
    if not np.all(np.isfinite(values)):
        raise FileFormatError(f'{at}: {key}="{text}" must be finite')
    return values


def orientation(attrs: dict[str, str], compiler: Compiler, at: str) -> np.ndarray:
    """The frame rotation (w, x, y, z) its attributes give; identity if none."""
    given = [k for k in ORIENTATIONS if k in attrs]
    if len(given) > 1:
        raise FileFormatError(f"{at}: orientation given twice ({', '.join(given)}); give one")
    if not given:
        return np.array([1.0, 0.0, 0.0, 0.0])
    key = given[0]
    if key == "quat":
        q = numbers(attrs[key], key, at, 4)
        if np.linalg.norm(q) < 1e-12:
            raise FileFormatError(f'{at}: quat="{attrs[key]}" is zero')
        return q / np.linalg.norm(q)
    if key == "axisangle":
        v = numbers(attrs[key], key, at, 4)
        return quat_from_axis_angle(_unit(v[:3], key, at), v[3] * compiler.angle)
    if key == "euler":
        q = np.array([1.0, 0.0, 0.0, 0.0])
        for c, a in zip(compiler.eulerseq, numbers(attrs[key], key, at, 3), strict=True):
            turn = quat_from_axis_angle(np.eye(3)["xyz".index(c.lower())], a * compiler.angle)
            q = quat_multiply(q, turn) if c.islower() else quat_multiply(turn, q)
        return q
    if key == "xyaxes":
        v = numbers(attrs[key], key, at, 6)
        x = _unit(v[:3], key, at)
        y = _unit(v[3:] - np.dot(x, v[3:]) * x, key, at)
        return quat_from_matrix(np.column_stack([x, y, np.cross(x, y)]))
    return quat_from_z(_unit(numbers(attrs[key], key, at, 3), key, at))


def quat_from_z(z: np.ndarray) -> np.ndarray:
    """The shortest rotation taking (0, 0, 1) to the unit vector z (MuJoCo's zaxis)."""
    axis = np.cross([0.0, 0.0, 1.0], z)
    s = np.linalg.norm(axis)
    angle = math.atan2(s, z[2])
    if s < 1e-14:
        return np.array([1.0, 0.0, 0.0, 0.0]) if z[2] > 0 else np.array([0.0, 1.0, 0.0, 0.0])
    return quat_from_axis_angle(axis / s, angle)


def _unit(v: np.ndarray, key: str, at: str) -> np.ndarray:
    n = np.linalg.norm(v)
    if n < 1e-12:
        raise FileFormatError(f"{at}: {key} has a zero direction")
    return v / n
