"""``nlpik figures FIGURE``: what one figure is — its joints (type, parent, axes, limits), DoF,
sites and link masses where known — for a built-in name or any figure file."""

from __future__ import annotations

import math

import numpy as np

from nlpik.cli.options import console


def _limit(v: float, unit: str) -> str:
    if not math.isfinite(v):
        return "-inf" if v < 0 else "inf"
    return f"{math.degrees(v):+.1f}°" if unit == "rad" else f"{v:+.4g} m"


def describe(figure) -> dict:
    """The figure as JSON-ready data: name, dof, joints, sites, masses (empty when unknown)."""
    joints = []
    for j in figure.joints:
        sl = figure.dof_slice(j.name) if j.mimic is None else None
        joints.append(
            {
                "name": j.name,
                "type": j.type,
                "parent": j.parent,
                "axes": [list(a) for a in j.axes],
                "lower": [None if not math.isfinite(v) else v for v in j.lower],
                "upper": [None if not math.isfinite(v) else v for v in j.upper],
                "coordinates": [] if sl is None else list(figure.dof_names[sl]),
                "mimic": None if j.mimic is None else j.mimic[0],
            }
        )
    return {
        "name": figure.name,
        "source": (figure.meta or {}).get("source"),
        "dof": figure.dof,
        "joints": joints,
        "sites": [{"name": s.name, "parent": s.parent, "xyz": list(s.xyz)} for s in figure.sites],
        "links_not_sites": list((figure.meta or {}).get("links_not_sites", ())),
        "masses": [
            {"link": m.name, "parent": m.parent, "mass": m.mass, "declared": m.declared}
            for m in getattr(figure, "masses", ())
        ],
        "total_mass": float(sum(m.mass for m in getattr(figure, "masses", ()))),
    }


def print_description(figure) -> None:
    """The readable form: a heading line, the joints table, the sites, the masses."""
    from rich.markup import escape
    from rich.table import Table

    doc = describe(figure)
    con = console()
    moving = sum(1 for j in figure.joints if j.type != "fixed")
    con.print(
        f"figure {escape(figure.name)!r}"
        + (f" ({escape(str(doc['source']))})" if doc["source"] else "")
        + f": {figure.dof} DoF, {len(figure.joints)} joints ({moving} moving), "
        f"{len(figure.sites)} sites"
        + (
            f", {doc['total_mass']:.4g} kg"
            if any(m["declared"] for m in doc["masses"])
            else ", no masses given"
        )
    )
    table = Table(title="joints")
    for col in ("joint", "type", "parent", "axes", "limits", "coordinates"):
        table.add_column(col, overflow="fold")
    for j, row in zip(figure.joints, doc["joints"], strict=True):
        unit = "m" if j.type == "prismatic" else "rad"
        limits = ", ".join(
            f"[{_limit(lo, unit)}, {_limit(hi, unit)}]"
            for lo, hi in zip(j.lower, j.upper, strict=True)
        )
        axes = " ".join("(" + ",".join(f"{v:g}" for v in np.round(a, 4)) + ")" for a in j.axes)
        coords = f"mimics {row['mimic']}" if row["mimic"] else ", ".join(row["coordinates"])
        table.add_row(
            escape(j.name), j.type, escape(j.parent or "-"), axes or "-", limits or "-",
            escape(coords or "-"),
        )  # fmt: skip
    con.print(table)
    con.print("sites: " + escape(", ".join(s.name for s in figure.sites)))
    if doc["links_not_sites"]:
        con.print(
            f"{len(doc['links_not_sites'])} more links are not sites (a URDF's sites are its root, "
            "leaf and frame links): "
            + escape(", ".join(doc["links_not_sites"]))
            + "; --all-links makes every link a site"
        )
    if doc["masses"]:
        masses = Table(title="link masses")
        for col in ("link", "on joint", "mass [kg]"):
            masses.add_column(col, justify="right" if col.startswith("mass") else "left")
        for m in doc["masses"]:
            flag = "" if m["declared"] else " (none given)"
            masses.add_row(
                escape(m["link"]), escape(m["parent"] or "world"), f"{m['mass']:.4g}{flag}"
            )
        con.print(masses)
