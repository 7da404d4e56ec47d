"""``nlpik figures``: the built-in figures (DoF, joints, sites)."""

from __future__ import annotations

import argparse
import json

from nlpik.cli.options import add_figure_options, console, figure_options, load_named_figure

# Built-in figures ``nlpik figures`` shows: (name, note).  chain-7 stands for chain-N.
BUILTIN_EXAMPLES: tuple[tuple[str, str], ...] = (
    ("chain-7", "chain-N: a snake of N revolute joints"),
    ("humanoid", "Jack-like human, fixed pelvis"),
    ("humanoid-hands", "humanoid with five-fingered hands"),
    ("octopus-8x12", "octopus-AxL: A arms of L links"),
    ("panda", "Franka Emika Panda arm (URDF sample)"),
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``figures`` subcommand."""
    p = sub.add_parser(
        "figures",
        help="list the built-in figures, or describe one figure or figure file",
        description="Without FIGURE: the built-in figures with DoF, joint count and site names. "
        "With FIGURE (a built-in name or a .urdf/.xml/.bvh/.toml file): its joints (type, "
        "parent, axes, limits, coordinates), DoF, sites and link masses where the file gives "
        "them.",
    )
    p.add_argument(
        "figure",
        nargs="?",
        metavar="FIGURE",
        help="a built-in name or a figure file to describe (default: list the built-ins)",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_figure_options(p)
    p.set_defaults(func=cmd_figures)


# ---- figures -------------------------------------------------------------------------------
def figure_rows(**options) -> list[dict]:
    """Summaries of the built-in figures, loaded with ``options`` (``floating_base=True``).

    One that cannot be built has ``available: False``.
    """
    from nlpik.figure.io import load_figure

    rows = []
    for name, note in BUILTIN_EXAMPLES:
        try:
            fig = load_figure(name, **options)
        except Exception as exc:  # an unfinished loader or missing sample must not hide the rest
            rows.append(
                {
                    "name": name,
                    "note": note,
                    "available": False,
                    "error": f"{type(exc).__name__}: {exc}",
                }
            )
            continue
        rows.append({**fig.summary(), "note": note, "available": True})
    return rows


def cmd_figures(args: argparse.Namespace) -> int:
    """``nlpik figures``: list the built-in figures, or describe one (a table, or JSON)."""
    if args.figure is not None:
        from nlpik.cli.describe import describe, print_description

        figure = load_named_figure(args.figure, **figure_options(args))
        if args.json:
            print(json.dumps(describe(figure), indent=2))
        else:
            print_description(figure)
        return 0
    rows = figure_rows(**figure_options(args))
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    from rich.markup import escape
    from rich.table import Table

    table = Table(
        title="Built-in figures", caption="chain-N and octopus-AxL take any size, e.g. chain-1000"
    )
    for col, kw in (
        ("figure", {"no_wrap": True}),
        ("DoF", {"justify": "right"}),
        ("joints", {"justify": "right"}),
        ("sites", {}),
        ("note", {}),
    ):
        table.add_column(col, **kw)
    for r in rows:
        if r["available"]:
            table.add_row(
                r["name"], str(r["dof"]), str(r["joints"]), ", ".join(r["sites"]), r["note"]
            )
        else:
            table.add_row(
                r["name"], "-", "-", f"[red]unavailable[/red] ({escape(r['error'])})", r["note"]
            )
    console().print(table)
    return 0
