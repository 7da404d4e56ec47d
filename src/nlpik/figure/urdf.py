"""Read a robot's kinematic tree from a URDF file into a :class:`~nlpik.figure.figure.Figure`.

Mapping (URDF → nlpik):

* every ``<joint>`` becomes a :class:`Joint` of the same name; ``revolute`` and ``prismatic``
  keep their ``<limit lower upper>`` (missing limits: ±inf), ``continuous`` is a revolute joint
  with no limits, ``fixed`` is a rigid offset.  ``floating`` and ``planar`` are refused.
* ``<origin xyz rpy>`` is ``T_parent_joint``; rpy are fixed-axis roll, pitch, yaw,
  R = Rz(yaw) Ry(pitch) Rx(roll).  ``<axis xyz>`` defaults to (1, 0, 0).
* the root link, the leaf links and the pure frame links (fixed-joint children without
  geometry or inertia: ``tool0``, ``flange``) become :class:`Site` s named after the link
  (:mod:`nlpik.figure.urdf_sites`; ``all_links=True``: every link): the child link of a joint is
  a site on that joint with identity offset; the root link is a site fixed to the world.  A
  joint whose parent link is the root has parent ``None``: the root link is the world frame.
  URDF keeps joint and link names apart, and so does nlpik: a joint and a site may share a name
  (quadrupeds and grippers often name a joint after its child link); goals name sites, ``--set``
  and posture references name joints, so no name is ambiguous.
* ``<mimic joint multiplier offset>`` (default ``mimic=True``): the joint's coordinate is
  multiplier · θ_mimicked + offset, with no free coordinate of its own (see
  :class:`~nlpik.figure.figure.Figure` for what ``dof``, ``dof_names`` and the limits then
  mean).  ``mimic=False`` keeps every mimicking joint free.  The tags are kept in
  ``figure.meta["mimic"]`` as ``{joint: (mimicked joint, multiplier, offset)}`` either way.
* ``floating_base=True`` puts the robot on a free root at its root link
  (:func:`~nlpik.figure.floating.with_floating_base`: ``root_xyz``, 3 translations, and
  ``root_rot``, a ball joint), for whole-body IK of humanoids and legged robots.
* ``<inertial>`` masses and ``<collision>`` geometry become the figure's link masses and capsules
  (:mod:`nlpik.figure.urdf_body`; ``massless=True`` takes a moving link without ``<inertial>`` as
  massless on purpose); visual, transmission and gazebo elements are ignored.

Errors are :class:`~nlpik.errors.FileFormatError` and name the file, the joint or link, and what
is wrong.  Units: metres, radians.
"""

from __future__ import annotations

from pathlib import Path
from xml.etree.ElementTree import Element, ParseError

import defusedxml.ElementTree as SafeET
import numpy as np
from defusedxml import DefusedXmlException

from nlpik.errors import FigureError, FileFormatError, choices, did_you_mean
from nlpik.figure.figure import Figure
from nlpik.figure.joint import Joint, Site
from nlpik.figure.urdf_body import link_bodies
from nlpik.figure.urdf_sites import site_links
from nlpik.spatial.quaternion import quat_from_rpy

URDF_JOINT_TYPES: tuple[str, ...] = ("revolute", "continuous", "prismatic", "fixed")


def load_urdf(
    source: str | Path,
    floating_base: bool = False,
    mimic: bool = True,
    massless: bool = False,
    all_links: bool = False,
) -> Figure:
    """Load a URDF robot as a figure.

    Args:
        source: a path to a ``.urdf`` file, or the XML text itself (a string starting with ``<``).
        floating_base: put the root link on a free root (3 translations and a ball joint).
        mimic: honour ``<mimic>`` tags (a mimicking joint follows its source); False keeps
            every joint a free coordinate.
        massless: a link moved by a joint but without ``<inertial>`` is massless on purpose
            (default: undeclared, and a centre-of-mass goal is refused naming it).
        all_links: make every link a site (default: the root, leaf and pure frame links).

    Returns:
        The figure, named after ``<robot name>``, with ``meta = {"source": ..., "format": "urdf",
        "root_link": ..., "mimic": {...}, "links_not_sites": (...)}``.

    Raises:
        FileFormatError: the file is missing, is not XML, or its tree is malformed; the message
            names the file and the offending joint or link.
    """
    text, where = _read(source)
    try:
        root = SafeET.fromstring(text)
    except ParseError as exc:
        raise FileFormatError(
            f"{where}: not well-formed XML ({exc}); a URDF file is XML with a <robot> root"
        ) from None
    except DefusedXmlException as exc:
        raise FileFormatError(
            f"{where}: refused unsafe XML ({type(exc).__name__}: {exc})"
        ) from None
    if root.tag != "robot":
        raise FileFormatError(
            f"{where}: the root element is <{root.tag}>; a URDF file has <robot> at its root"
        )
    name = root.get("name") or (Path(where).stem if where != "<string>" else "urdf")
    figure = _build(root, name, where, bool(mimic), bool(massless), bool(all_links))
    if floating_base:
        from nlpik.figure.floating import with_floating_base

        try:
            figure = with_floating_base(figure)
        except FigureError as exc:
            raise FileFormatError(f"{where}: {exc}") from None
    return figure


def _read(source: str | Path) -> tuple[str, str]:
    if isinstance(source, str) and source.lstrip().startswith("<"):
        return source, "<string>"
    path = Path(source)
    try:
        return path.read_text(encoding="utf-8"), str(path)
    except FileNotFoundError:
        raise FileFormatError(f"{path}: no such URDF file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FileFormatError(f"{path}: cannot read URDF file ({exc})") from None


def _build(
    robot: Element, name: str, where: str, honour_mimic: bool, massless: bool, all_links: bool
) -> Figure:
    links: list[str] = []
    for i, el in enumerate(robot.findall("link")):
        link = el.get("name")
        if not link:
            raise FileFormatError(f"{where}: <link> number {i + 1} has no name attribute")
        if link in links:
            raise FileFormatError(
                f"{where}: link {link!r} is defined twice; link names must be unique"
            )
        links.append(link)
    link_set = set(links)

    parsed: list[dict] = []
    child_of: dict[str, str] = {}  # child link → joint
    for i, el in enumerate(robot.findall("joint")):
        spec = _joint_spec(el, i, where, link_set)
        if spec["name"] in (p["name"] for p in parsed):
            raise FileFormatError(
                f"{where}: joint {spec['name']!r} is defined twice; joint names must be unique"
            )
        child = spec["child"]
        if child in child_of:
            raise FileFormatError(
                f"{where}: joint {spec['name']!r}: link {child!r} is already the child of joint "
                f"{child_of[child]!r}; a link can be the child of only one joint (URDF is a tree)"
            )
        child_of[child] = spec["name"]
        parsed.append(spec)

    if not links:
        raise FileFormatError(
            f"{where}: robot {name!r} has no <link> elements; a URDF needs at least one link"
        )
    roots = [link for link in links if link not in child_of]
    if len(roots) != 1:
        if not roots:
            raise FileFormatError(
                f"{where}: every link is the child of a joint, so the joints form a cycle; "
                "a URDF tree needs exactly one root link"
            )
        raise FileFormatError(
            f"{where}: {len(roots)} root links ({choices(roots)}) are the child of no joint; a "
            "URDF tree has exactly one root link — connect the others with a joint"
        )
    root_link = roots[0]
    _check_connected(parsed, root_link, where)

    joints = []
    mimic: dict[str, tuple[str, float, float]] = {}
    by_name = {spec["name"]: spec for spec in parsed}
    for spec in parsed:
        parent = None if spec["parent"] == root_link else child_of[spec["parent"]]
        follows = None
        if spec["mimic"] is not None:
            mimic[spec["name"]] = spec["mimic"]
            if honour_mimic:
                follows = _checked_mimic(spec, by_name, where)
        try:
            joints.append(
                Joint(
                    spec["name"],
                    parent,
                    spec["type"],
                    spec["axes"],
                    spec["xyz"],
                    spec["quat"],
                    spec["lower"],
                    spec["upper"],
                    mimic=follows,
                )
            )
        except FigureError as exc:
            raise FileFormatError(f"{where}: joint {spec['name']!r}: {exc}") from None
    kept, left_out = site_links(robot, links, parsed, root_link, all_links)
    sites = [Site(link, child_of.get(link)) for link in kept]
    fixed = {spec["name"] for spec in parsed if spec["type"] == "fixed"}
    parent_joint = {link: child_of.get(link) for link in links}
    masses, shapes, meshes = link_bodies(robot, parent_joint, fixed, where, _numbers, massless)
    meta = {"source": where, "format": "urdf", "root_link": root_link, "mimic": mimic}
    meta["links_not_sites"] = left_out
    if meshes:
        meta["collision_meshes_skipped"] = meshes
    try:
        return Figure(name, tuple(joints), tuple(sites), meta=meta, masses=masses, shapes=shapes)
    except FigureError as exc:
        raise FileFormatError(f"{where}: {exc}") from None


def _checked_mimic(
    spec: dict, by_name: dict[str, dict], where: str
) -> tuple[str, float, float] | None:
    """The ``(source, multiplier, offset)`` a joint follows, or an error naming it and its tag."""
    at = f'{where}: joint {spec["name"]!r}: <mimic joint="{spec["mimic"][0]}">'
    if spec["type"] == "fixed":
        return None  # a fixed joint has no coordinate to couple; the tag changes nothing
    source = spec["mimic"][0]
    if source not in by_name:
        hint = did_you_mean(source, by_name)
        moving = sorted(n for n, p in by_name.items() if p["type"] != "fixed")
        raise FileFormatError(f"{at} names no joint of the robot{hint}; valid: {choices(moving)}")
    if by_name[source]["type"] == "fixed":
        raise FileFormatError(
            f"{at}: {source!r} is a fixed joint, which has no coordinate to follow"
        )
    return spec["mimic"]


def _joint_spec(el: Element, index: int, where: str, links: set[str]) -> dict:
    """The fields of one ``<joint>`` element, checked."""
    name = el.get("name")
    if not name:
        raise FileFormatError(f"{where}: <joint> number {index + 1} has no name attribute")
    at = f"{where}: joint {name!r}"
    jtype = el.get("type")
    if jtype not in URDF_JOINT_TYPES:
        got = "no type attribute" if jtype is None else f"type {jtype!r}"
        raise FileFormatError(
            f"{at}: {got} is not supported; valid types: {', '.join(URDF_JOINT_TYPES)}"
        )
    ends = {}
    for tag in ("parent", "child"):
        sub = el.find(tag)
        if sub is None or not sub.get("link"):
            raise FileFormatError(
                f'{at}: missing <{tag} link="..."/>; every joint names a parent and a child link'
            )
        link = sub.get("link")
        if link not in links:
            raise FileFormatError(
                f"{at}: {tag} link {link!r} is not defined; defined links: {choices(sorted(links))}"
            )
        ends[tag] = link
    if ends["parent"] == ends["child"]:
        raise FileFormatError(f"{at}: parent and child are the same link {ends['parent']!r}")

    origin = el.find("origin")
    xyz = _numbers(origin, "xyz", 3, f"{at}: <origin>", (0.0, 0.0, 0.0))
    rpy = _numbers(origin, "rpy", 3, f"{at}: <origin>", (0.0, 0.0, 0.0))
    quat = tuple(float(x) for x in quat_from_rpy(*rpy))
    axis = _numbers(el.find("axis"), "xyz", 3, f"{at}: <axis>", (1.0, 0.0, 0.0))
    if jtype != "fixed" and np.linalg.norm(axis) < 1e-9:
        raise FileFormatError(f'{at}: <axis xyz> is zero; give a direction such as "0 0 1"')

    lower, upper = -np.inf, np.inf
    limit = el.find("limit")
    if jtype in ("revolute", "prismatic") and limit is not None:
        lower = _numbers(limit, "lower", 1, f"{at}: <limit>", (-np.inf,), allow_inf=True)[0]
        upper = _numbers(limit, "upper", 1, f"{at}: <limit>", (np.inf,), allow_inf=True)[0]
        if lower > upper:
            raise FileFormatError(
                f"{at}: <limit> lower {lower} > upper {upper}; need lower <= upper"
            )

    mimic = None
    mim = el.find("mimic")
    if mim is not None:
        mimic = (
            mim.get("joint", ""),
            _numbers(mim, "multiplier", 1, f"{at}: <mimic>", (1.0,))[0],
            _numbers(mim, "offset", 1, f"{at}: <mimic>", (0.0,))[0],
        )
    ntype = {"continuous": "revolute"}.get(jtype, jtype)
    return {
        "name": name,
        "type": ntype,
        "parent": ends["parent"],
        "child": ends["child"],
        "xyz": xyz,
        "quat": quat,
        "axes": () if ntype == "fixed" else (axis,),
        "lower": lower,
        "upper": upper,
        "mimic": mimic,
    }


def _numbers(
    el: Element | None,
    attr: str,
    n: int,
    at: str,
    default: tuple[float, ...],
    allow_inf: bool = False,
) -> tuple[float, ...]:
    """Attribute ``attr`` of ``el`` as ``n`` floats (finite unless ``allow_inf``), or ``default`` if
    absent."""
    if el is None or el.get(attr) is None:
        return default
    text = el.get(attr, "")
    parts = text.split()
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise FileFormatError(f'{at}: {attr}="{text}" is not {n} number(s)') from None
    if len(values) != n:
        raise FileFormatError(f'{at}: {attr}="{text}" has {len(values)} number(s); expected {n}')
    if np.any(np.isnan(values)) or (not allow_inf and not np.all(np.isfinite(values))):
        raise FileFormatError(
            f'{at}: {attr}="{text}" must be {"a number" if allow_inf else "finite"}'
        )
    return values


def _check_connected(parsed: list[dict], root_link: str, where: str) -> None:
    """Every joint must hang below the root link (otherwise some joints form a cycle)."""
    below: dict[str, list[dict]] = {}
    for spec in parsed:
        below.setdefault(spec["parent"], []).append(spec)
    reached: set[str] = set()
    stack = [root_link]
    while stack:
        for spec in below.get(stack.pop(), []):
            reached.add(spec["name"])
            stack.append(spec["child"])
    lost = [spec["name"] for spec in parsed if spec["name"] not in reached]
    if lost:
        raise FileFormatError(
            f"{where}: joints {choices(lost)} are not connected to the root link "
            f"{root_link!r}; their links form a cycle"
        )
