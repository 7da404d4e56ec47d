"""``nlpik fk``: every site's world position, rotation and 9D end effector e = (p, x̂, ŷ) at a
joint vector (the rest pose unless told otherwise)."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from nlpik.cli.options import (
    add_figure_argument,
    add_figure_options,
    add_pose_options,
    console,
    figure_options,
    load_named_figure,
    resolve_q,
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``fk`` subcommand."""
    p = sub.add_parser(
        "fk",
        help="forward kinematics of a figure at a joint vector",
        description="World position [m], rotation and 9D end effector e = (p, x-axis, y-axis) of "
        "each site. The joint vector is the rest pose unless --q/--q-file is given; "
        "--joint then changes single coordinates. Values are radians (metres for "
        "prismatic joints); a 'deg' suffix (e.g. 90deg) converts degrees. Write a "
        "list that starts with a minus sign as --q=-0.5,1,0.",
    )
    add_figure_argument(p)
    add_pose_options(p, role="the joint vector")
    p.add_argument(
        "--site",
        action="append",
        default=[],
        metavar="S",
        help="only these sites (repeatable, or comma separated)",
    )
    p.add_argument(
        "--com",
        action="store_true",
        help="also the centre of mass [m] and the total mass [kg] (the figure's mass model)",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_figure_options(p)
    p.set_defaults(func=cmd_fk)


def site_frames(figure, q: np.ndarray, sites: list[str] | None = None) -> dict[str, dict]:
    """Per site: ``position`` (3,) [m], ``rotation`` (3, 3) and ``e9`` (9,) = (p, x̂, ŷ)."""
    from nlpik.kinematics.fk import kinematics

    names = [s.name for s in figure.sites] if not sites else sites
    for n in names:
        figure.site(n)  # raises with the valid names
    P, R = kinematics(figure).sites(q)
    out = {}
    for n in names:
        i = figure.site_index[n]
        p, r = P[i], R[i]
        out[n] = {"position": p, "rotation": r, "e9": np.concatenate([p, r[:, 0], r[:, 1]])}
    return out


def cmd_fk(args: argparse.Namespace) -> int:
    """``nlpik fk``: print the world frames of a figure's sites at a joint vector."""
    figure = load_named_figure(args.figure, **figure_options(args))
    q = resolve_q(args, figure)
    wanted = [s.strip() for item in args.site for s in item.split(",") if s.strip()]
    frames = site_frames(figure, q, wanted or None)
    com = centre_of_mass(figure, q) if args.com else None
    if args.json:
        doc = {
            "figure": figure.name,
            "dof": figure.dof,
            "q": q.tolist(),
            "dof_names": list(figure.dof_names),
            "sites": {n: {k: v.tolist() for k, v in f.items()} for n, f in frames.items()},
        }
        if figure.mimics:  # the full joint vector, mimic joints included
            doc["full_q"] = figure.expand(q).tolist()
            doc["full_dof_names"] = list(figure.full_dof_names)
        if com is not None:
            doc["com"] = com
        print(json.dumps(doc, indent=2))
        return 0
    print_fk_table(figure, q, frames)
    if com is not None:
        note = (
            f"; massless, no mass given: {', '.join(com['undeclared'])}"
            if com["undeclared"]
            else ""
        )
        console().print(
            f"centre of mass {vec_text(com['position'])} m, total mass {com['total_mass']:.6g} kg "
            f"({com['links']} links{note})"
        )
    return 0


def centre_of_mass(figure, q: np.ndarray) -> dict:
    """``position`` [m] of the centre of mass at ``q``, ``total_mass`` [kg], the number of
    ``links`` with a mass and the ``undeclared`` ones (moving links the file gave no mass)."""
    from nlpik.figure.mass import undeclared
    from nlpik.kinematics.fk import kinematics

    return {
        "position": kinematics(figure).com(q).tolist(),
        "total_mass": figure.total_mass,
        "links": sum(1 for m in figure.masses if m.mass > 0),
        "undeclared": undeclared(figure.masses),
    }


def vec_text(v, digits: int = 4) -> str:
    """``(+0.1234, -0.5000, +0.0000)``; values that round to zero print without a minus sign."""
    v = np.round(np.asarray(v, dtype=float), digits) + 0.0
    return "(" + ", ".join(f"{x:+.{digits}f}" for x in v) + ")"


def print_fk_table(figure, q: np.ndarray, frames: dict[str, dict]) -> None:
    """The readable form of ``nlpik fk``: one row per site."""
    from rich.markup import escape
    from rich.table import Table

    con = console()
    moved = np.flatnonzero(q != figure.rest)
    desc = (
        "rest pose"
        if moved.size == 0
        else (
            f"rest pose except {moved.size} coordinate(s)"
            if moved.size <= 8 and moved.size < figure.dof
            else "given joint vector"
        )
    )
    mimic = f" ({len(figure.mimics)} mimic joints follow others)" if figure.mimics else ""
    con.print(
        f"figure {figure.name!r}: {figure.dof} DoF, {len(figure.joints)} joints{mimic}; q = {desc}"
    )
    for i in moved[:8] if moved.size <= 8 else []:
        con.print(f"  {figure.dof_names[i]} = {q[i]:+.6g} rad ({math.degrees(q[i]):+.2f} deg)")
    table = Table(
        caption=escape(
            "rotation R = [x-axis y-axis z-axis] (columns, world frame); "
            "9D end effector e = (position, x-axis, y-axis)"
        )
    )
    for col in ("site", "position [m]", "x-axis", "y-axis", "z-axis"):
        table.add_column(escape(col), no_wrap=True)
    for n, f in frames.items():
        r = f["rotation"]
        table.add_row(
            escape(n),
            vec_text(f["position"]),
            vec_text(r[:, 0]),
            vec_text(r[:, 1]),
            vec_text(r[:, 2]),
        )
    con.print(table)
