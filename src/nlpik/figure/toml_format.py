"""nlpik's own figure file: a small TOML format that round-trips a :class:`Figure` exactly.

Layout (every number a TOML float, angles in radians, lengths in metres)::

    format = "nlpik-figure"
    version = 1

    [figure]
    name = "chain-3"

    [figure.meta]            # optional; scalar entries only
    builtin = "chain"

    [[joint]]
    name = "j0"
    # parent omitted: attached to the world
    type = "revolute"        # revolute | prismatic | ball | fixed
    axes = [[0.0, 0.0, 1.0]] # or letters, "zxy"; omitted for fixed and ball joints
    xyz = [0.0, 0.0, 0.0]    # T_parent_joint translation
    quat = [1.0, 0.0, 0.0, 0.0]  # T_parent_joint rotation (w, x, y, z)
    lower = [-2.6]           # per axis; -inf / inf for none
    upper = [2.6]
    rest = [0.0]
    # mimic = { joint = "j1", multiplier = 1.0, offset = 0.0 }   # optional: follow joint j1

    [[site]]
    name = "tip"
    parent = "j2"
    xyz = [0.33, 0.0, 0.0]
    quat = [1.0, 0.0, 0.0, 0.0]

    [[mass]]                 # optional: the mass model (nlpik.figure.mass)
    name = "link2"
    parent = "j2"
    mass = 1.5               # [kg]
    com = [0.15, 0.0, 0.0]   # centre of mass in the parent joint's frame
    # declared = false       # a moving link its source gave no mass

    [[shape]]                # optional: collision capsules (nlpik.figure.shapes); a = b: sphere
    name = "link2"
    parent = "j2"
    a = [0.0, 0.0, 0.0]
    b = [0.33, 0.0, 0.0]
    radius = 0.03

On reading, only ``name`` is required for a joint (``type`` defaults to revolute, ``axes`` to
z, ``xyz``/``quat`` to the identity, limits to none, ±π per component for a ball joint) and a
single number may stand for a one-axis ``lower``/``upper``/``rest``.  A ball joint has three
coordinates, the rotation vector of its turn in the joint frame, and no ``axes`` key; ``mimic``
makes a one-axis joint follow another (``multiplier`` defaults to 1, ``offset`` to 0).  Errors
name the file and the key path (``joint[3].axes``) and say what is valid.  Floats are written
with ``repr``, so values read back bit for bit.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable
from pathlib import Path

from nlpik.errors import FigureError, FileFormatError, choices, did_you_mean
from nlpik.figure.figure import Figure
from nlpik.figure.joint import JOINT_TYPES, Joint, Site
from nlpik.figure.mass import LinkMass
from nlpik.figure.shapes import Capsule

FORMAT_NAME = "nlpik-figure"
FORMAT_VERSION = 1
_LETTERS = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
_TOP_KEYS = ("format", "version", "figure", "joint", "site", "mass", "shape")
_FIGURE_KEYS = ("name", "meta")
_JOINT_KEYS = ("name", "parent", "type", "axes", "xyz", "quat", "lower", "upper", "rest", "mimic")
_MIMIC_KEYS = ("joint", "multiplier", "offset")
_SITE_KEYS = ("name", "parent", "xyz", "quat")
_MASS_KEYS = ("name", "parent", "mass", "com", "declared")
_SHAPE_KEYS = ("name", "parent", "a", "b", "radius")


# ---- writing --------------------------------------------------------------------------------
def save_figure_toml(figure: Figure, path: str | Path) -> Path:
    """Write ``figure`` to ``path`` in nlpik's TOML format; returns the path."""
    path = Path(path)
    path.write_text(figure_to_toml(figure), encoding="utf-8")
    return path


def figure_to_toml(figure: Figure) -> str:
    """The TOML text of ``figure`` (see the module docstring for the layout)."""
    out = [
        f"# nlpik figure: {figure.dof} DoF, {len(figure.joints)} joints, {len(figure.sites)} sites",
        f"format = {_str(FORMAT_NAME)}",
        f"version = {FORMAT_VERSION}",
        "",
        "[figure]",
        f"name = {_str(figure.name)}",
    ]
    meta = {
        k: v
        for k, v in figure.meta.items()
        if k not in ("source", "format")
        and isinstance(k, str)
        and isinstance(v, (str, bool, int, float))
    }
    if meta:
        out += ["", "[figure.meta]"] + [f"{_key(k)} = {_scalar(v)}" for k, v in meta.items()]
    for j in figure.joints:
        out += ["", "[[joint]]", f"name = {_str(j.name)}"]
        if j.parent is not None:
            out.append(f"parent = {_str(j.parent)}")
        out.append(f"type = {_str(j.type)}")
        if j.dof and j.type != "ball":
            out.append(f"axes = [{', '.join(_floats(a) for a in j.axes)}]")
        out += [f"xyz = {_floats(j.origin_xyz)}", f"quat = {_floats(j.origin_quat)}"]
        if j.dof:
            out += [
                f"lower = {_floats(j.lower)}",
                f"upper = {_floats(j.upper)}",
                f"rest = {_floats(j.rest)}",
            ]
        if j.mimic is not None:
            src, factor, offset = j.mimic
            out.append(
                f"mimic = {{ joint = {_str(src)}, multiplier = {_float(factor)}, "
                f"offset = {_float(offset)} }}"
            )
    for s in figure.sites:
        out += ["", "[[site]]", f"name = {_str(s.name)}"]
        if s.parent is not None:
            out.append(f"parent = {_str(s.parent)}")
        out += [f"xyz = {_floats(s.xyz)}", f"quat = {_floats(s.quat)}"]
    for m in figure.masses:
        out += ["", "[[mass]]", f"name = {_str(m.name)}"]
        if m.parent is not None:
            out.append(f"parent = {_str(m.parent)}")
        out += [f"mass = {_float(m.mass)}", f"com = {_floats(m.com)}"]
        if not m.declared:
            out.append("declared = false")
    for c in figure.shapes:
        out += ["", "[[shape]]", f"name = {_str(c.name)}"]
        if c.parent is not None:
            out.append(f"parent = {_str(c.parent)}")
        out += [f"a = {_floats(c.a)}", f"b = {_floats(c.b)}", f"radius = {_float(c.radius)}"]
    return "\n".join(out) + "\n"


def _float(x: float) -> str:
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)  # shortest text that reads back to the same double; valid TOML


def _floats(xs: Iterable[float]) -> str:
    return "[" + ", ".join(_float(x) for x in xs) + "]"


_ESCAPES = {
    '"': '\\"',
    "\\": "\\\\",
    "\b": "\\b",
    "\t": "\\t",
    "\n": "\\n",
    "\f": "\\f",
    "\r": "\\r",
}


def _str(s: str) -> str:
    """A TOML basic string."""
    body = []
    for ch in s:
        if ch in _ESCAPES:
            body.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            body.append(f"\\u{ord(ch):04X}")
        else:
            body.append(ch)
    return '"' + "".join(body) + '"'


def _key(k: str) -> str:
    bare = k and all(c.isascii() and (c.isalnum() or c in "_-") for c in k)
    return k if bare else _str(k)


def _scalar(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return _float(v)
    return _str(v)


# ---- reading --------------------------------------------------------------------------------
def load_figure_toml(path: str | Path) -> Figure:
    """Read a figure written by :func:`save_figure_toml` (or by hand in the same layout).

    Raises:
        FileFormatError: the file is missing, not TOML, or a key is missing or malformed; the
            message names the file and the key path (``joint[3].axes``) and what is valid.
    """
    path = Path(path)
    try:
        with path.open("rb") as fh:
            doc = tomllib.load(fh)
    except FileNotFoundError:
        raise FileFormatError(f"{path}: no such nlpik TOML figure file") from None
    except tomllib.TOMLDecodeError as exc:
        raise FileFormatError(f"{path}: not valid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FileFormatError(f"{path}: cannot read ({exc})") from None
    return figure_from_dict(doc, str(path))


def figure_from_dict(doc: dict, where: str = "<dict>") -> Figure:
    """Build a figure from the parsed TOML table ``doc``; ``where`` names the source in errors."""
    _known(doc, _TOP_KEYS, where, "top level")
    fmt = doc.get("format", FORMAT_NAME)
    if fmt != FORMAT_NAME:
        raise FileFormatError(
            f"{where}: format = {fmt!r}; an nlpik figure file has format = {FORMAT_NAME!r}"
        )
    version = doc.get("version", FORMAT_VERSION)
    if version != FORMAT_VERSION:
        raise FileFormatError(
            f"{where}: version = {version!r}; this nlpik reads version {FORMAT_VERSION}"
        )
    fig_table = _table(doc.get("figure", {}), where, "figure")
    _known(fig_table, _FIGURE_KEYS, where, "figure")
    name = _string(fig_table, "name", where, "figure", default=Path(where).stem)
    meta = dict(_table(fig_table.get("meta", {}), where, "figure.meta"))
    meta.update(source=where, format="toml")

    joints = []
    for i, entry in enumerate(_array_of_tables(doc, "joint", where)):
        joints.append(_joint(entry, where, f"joint[{i}]"))
    sites = []
    for i, entry in enumerate(_array_of_tables(doc, "site", where)):
        sites.append(_site(entry, where, f"site[{i}]"))
    masses = [
        _mass(e, where, f"mass[{i}]") for i, e in enumerate(_array_of_tables(doc, "mass", where))
    ]
    shapes = [
        _shape(e, where, f"shape[{i}]") for i, e in enumerate(_array_of_tables(doc, "shape", where))
    ]
    try:
        return Figure(
            name, tuple(joints), tuple(sites), meta=meta, masses=tuple(masses), shapes=tuple(shapes)
        )
    except FigureError as exc:
        raise FileFormatError(f"{where}: {exc}") from None


def _joint(entry: dict, where: str, key: str) -> Joint:
    _known(entry, _JOINT_KEYS, where, key)
    name = _string(entry, "name", where, key)
    parent = _string(entry, "parent", where, key, default=None)
    jtype = _string(entry, "type", where, key, default="revolute")
    if jtype not in JOINT_TYPES:
        raise FileFormatError(
            f"{where}: {key}.type = {jtype!r}; valid types: {', '.join(JOINT_TYPES)}"
        )
    axes: tuple = ()
    if jtype == "ball":
        if "axes" in entry:
            raise FileFormatError(
                f"{where}: {key}.axes: a ball joint has no axes (its coordinates "
                "are a rotation vector in the joint frame); remove the key and "
                "orient the joint with quat"
            )
        axes = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    elif jtype != "fixed":
        raw = entry.get("axes", "z")
        if isinstance(raw, str):
            if not raw or len(raw) > 3 or any(c not in _LETTERS for c in raw.lower()):
                raise FileFormatError(
                    f"{where}: {key}.axes = {raw!r}; axis letters are x, y, z "
                    '(1 to 3 of them, e.g. "zxy"), or give vectors [[0.0, 0.0, 1.0], ...]'
                )
            axes = tuple(_LETTERS[c] for c in raw.lower())
        elif (
            isinstance(raw, list)
            and 1 <= len(raw) <= 3
            and all(isinstance(a, list) and len(a) == 3 and all(_is_num(x) for x in a) for a in raw)
        ):
            axes = tuple(tuple(float(x) for x in a) for a in raw)
        else:
            raise FileFormatError(
                f"{where}: {key}.axes = {raw!r}; a {jtype} joint needs 1 to 3 axes: "
                'letters such as "zxy" or vectors [[0.0, 0.0, 1.0], ...]'
            )
    elif "axes" in entry and entry["axes"] not in ([], ""):
        raise FileFormatError(
            f"{where}: {key}.axes: a fixed joint has no axes; remove the key or use type = "
            '"revolute" / "prismatic"'
        )
    k = len(axes)
    xyz = _numbers(entry, "xyz", 3, where, key, (0.0, 0.0, 0.0))
    quat = _numbers(entry, "quat", 4, where, key, (1.0, 0.0, 0.0, 0.0))
    limits = {}
    for lim in ("lower", "upper", "rest"):
        if lim not in entry:
            limits[lim] = None
        elif k == 1 and _is_num(entry[lim]):
            limits[lim] = (float(entry[lim]),)
        else:
            limits[lim] = _numbers(entry, lim, k, where, key, None, finite=lim == "rest")
    mimic = _mimic(entry, where, key)
    try:
        return Joint(
            name,
            parent,
            jtype,
            axes,
            xyz,
            quat,
            limits["lower"],
            limits["upper"],
            limits["rest"],
            mimic,
        )
    except FigureError as exc:
        raise FileFormatError(f"{where}: {key}: {exc}") from None


def _mimic(entry: dict, where: str, key: str) -> tuple[str, float, float] | None:
    """``mimic = { joint, multiplier, offset }`` of a joint table, checked."""
    if "mimic" not in entry:
        return None
    table = entry["mimic"]
    at = f"{key}.mimic"
    if not isinstance(table, dict):
        raise FileFormatError(
            f'{where}: {at} must be a table {{ joint = "...", '
            f"multiplier = 1.0, offset = 0.0 }}; got {table!r}"
        )
    _known(table, _MIMIC_KEYS, where, at)
    source = _string(table, "joint", where, at)
    numbers = []
    for k, default in (("multiplier", 1.0), ("offset", 0.0)):
        v = table.get(k, default)
        if not _is_num(v) or not math.isfinite(float(v)):
            raise FileFormatError(f"{where}: {at}.{k} = {v!r}; it must be a finite number")
        numbers.append(float(v))
    return (source, numbers[0], numbers[1])


def _site(entry: dict, where: str, key: str) -> Site:
    _known(entry, _SITE_KEYS, where, key)
    name = _string(entry, "name", where, key)
    parent = _string(entry, "parent", where, key, default=None)
    xyz = _numbers(entry, "xyz", 3, where, key, (0.0, 0.0, 0.0))
    quat = _numbers(entry, "quat", 4, where, key, (1.0, 0.0, 0.0, 0.0))
    try:
        return Site(name, parent, xyz, quat)
    except FigureError as exc:
        raise FileFormatError(f"{where}: {key}: {exc}") from None


def _scalar_number(entry: dict, key: str, where: str, at: str) -> float:
    value = entry.get(key)
    if not _is_num(value) or not math.isfinite(float(value)):
        raise FileFormatError(f"{where}: {at}.{key} = {value!r}; it must be a finite number")
    return float(value)


def _mass(entry: dict, where: str, key: str) -> LinkMass:
    _known(entry, _MASS_KEYS, where, key)
    declared = entry.get("declared", True)
    if not isinstance(declared, bool):
        raise FileFormatError(f"{where}: {key}.declared = {declared!r}; it must be true or false")
    try:
        return LinkMass(
            _string(entry, "name", where, key),
            _string(entry, "parent", where, key, default=None),
            _scalar_number(entry, "mass", where, key),
            _numbers(entry, "com", 3, where, key, (0.0, 0.0, 0.0)),
            declared,
        )
    except FigureError as exc:
        raise FileFormatError(f"{where}: {key}: {exc}") from None


def _shape(entry: dict, where: str, key: str) -> Capsule:
    _known(entry, _SHAPE_KEYS, where, key)
    a = _numbers(entry, "a", 3, where, key, (0.0, 0.0, 0.0))
    try:
        return Capsule(
            _string(entry, "name", where, key),
            _string(entry, "parent", where, key, default=None),
            a,
            _numbers(entry, "b", 3, where, key, a),
            _scalar_number(entry, "radius", where, key),
        )
    except FigureError as exc:
        raise FileFormatError(f"{where}: {key}: {exc}") from None


# ---- checked access -------------------------------------------------------------------------
_MISSING = object()


def _known(table: dict, keys: tuple[str, ...], where: str, at: str) -> None:
    for k in table:
        if k not in keys:
            raise FileFormatError(
                f"{where}: unknown key {k!r} in {at}{did_you_mean(k, keys)}; valid keys: "
                f"{choices(keys)}"
            )


def _table(value, where: str, key: str) -> dict:
    if not isinstance(value, dict):
        raise FileFormatError(
            f"{where}: {key} must be a table ([{key}]); got {type(value).__name__}"
        )
    return value


def _array_of_tables(doc: dict, key: str, where: str) -> list[dict]:
    value = doc.get(key, [])
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise FileFormatError(f"{where}: {key} must be an array of tables ([[{key}]] entries)")
    return value


def _string(table: dict, key: str, where: str, at: str, default=_MISSING):
    if key not in table:
        if default is _MISSING:
            raise FileFormatError(f"{where}: {at}.{key} is missing; it must be a non-empty string")
        return default
    value = table[key]
    if not isinstance(value, str) or not value:
        raise FileFormatError(f"{where}: {at}.{key} = {value!r}; it must be a non-empty string")
    return value


def _is_num(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _numbers(table: dict, key: str, n: int, where: str, at: str, default, finite: bool = True):
    if key not in table:
        return default
    value = table[key]
    ok = isinstance(value, list) and len(value) == n and all(_is_num(x) for x in value)
    if ok:
        floats = tuple(float(x) for x in value)
        if any(math.isnan(x) for x in floats) or (
            finite and not all(math.isfinite(x) for x in floats)
        ):
            ok = False
    if not ok:
        kind = "finite numbers" if finite else "numbers (inf and -inf allowed)"
        raise FileFormatError(f"{where}: {at}.{key} = {value!r}; it must be a list of {n} {kind}")
    return floats
