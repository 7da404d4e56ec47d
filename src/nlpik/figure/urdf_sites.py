"""Which links of a URDF become sites (the frames goals name).

A robot description names many links: every moving body, and the frames someone added on
purpose with a fixed joint (``tool0``, ``flange``, ``panda_hand_tcp``, ``left_sole_link``,
camera optical frames).  Goals are put on the latter and on the ends of the tree, rarely on an
intermediate body (``wrist_2_link``), so by default the sites are

* the **root link** (the world frame of a fixed robot; the base of a floating one),
* every **leaf link** (the child of no joint: end effectors, feet, fingertips, tool frames),
* every **frame link**: the child of a fixed joint that has no ``<visual>``, ``<collision>`` or
  ``<inertial>`` of its own — a pure frame (UR's ``flange``, Panda's ``panda_link8``), the
  frames Pinocchio keeps for fixed joints and MuJoCo's importer would fuse away.

``all_links=True`` makes every link a site, as before.  The links left out are kept in
``figure.meta["links_not_sites"]``; :meth:`~nlpik.figure.figure.Figure.no_site` then tells a
goal that names one how to ask for every link.
"""

from __future__ import annotations

from xml.etree.ElementTree import Element

#: What makes a link a body rather than a pure frame.
_BODY_TAGS = ("visual", "collision", "inertial")


def site_links(
    robot: Element, links: list[str], parsed: list[dict], root_link: str, all_links: bool
) -> tuple[list[str], tuple[str, ...]]:
    """``(site links in file order, links left out)`` of a URDF (see the module docstring).

    ``parsed`` are the joints' specs (``parent``, ``child``, ``type``).
    """
    if all_links:
        return list(links), ()
    parents = {spec["parent"] for spec in parsed}
    fixed_children = {spec["child"] for spec in parsed if spec["type"] == "fixed"}
    bodies = {
        el.get("name")
        for el in robot.findall("link")
        if any(el.find(tag) is not None for tag in _BODY_TAGS)
    }
    keep = [
        link
        for link in links
        if link == root_link
        or link not in parents
        or (link in fixed_children and link not in bodies)
    ]
    kept = set(keep)
    return keep, tuple(link for link in links if link not in kept)
