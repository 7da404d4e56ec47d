"""``nlpik cache``: the compiled-code cache — what is in it, how big, and clearing it.

``nlpik cache`` lists every artefact (name, size, when it was written, whether its checksum
holds) with the folder and the total; ``--json`` prints the same as JSON; ``--clear`` deletes
every artefact, checksum, lock and temporary file (later solves run in CasADi's virtual machine
while the libraries are built again in the background).
"""

from __future__ import annotations

import argparse
import json
import time


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``cache`` subcommand."""
    p = sub.add_parser(
        "cache",
        help="list the compiled-code cache, its size, or clear it",
        description="List the compiled artefacts in the cache folder ($NLPIK_CACHE_DIR/compiled, "
        "else $XDG_CACHE_HOME/nlpik/compiled, else ~/.cache/nlpik/compiled) with their size, "
        "age and checksum, and the total; --clear deletes them.",
    )
    p.add_argument("--clear", action="store_true", help="delete every artefact in the cache")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=cmd_cache)


def _size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    return f"{n:.1f} GB"


def cmd_cache(args: argparse.Namespace) -> int:
    """``nlpik cache``: list or clear the compiled-code cache."""
    from nlpik.compiled import cache

    folder = cache.cache_dir()
    if args.clear:
        count, freed = cache.clear()
        doc = {"folder": str(folder), "removed": count, "freed_bytes": freed}
        if args.json:
            print(json.dumps(doc, indent=2))
        else:
            print(f"{folder}: removed {count} files, {_size(freed)}")
        return 0
    items = cache.entries()
    total = sum(e.size for e in items)
    if args.json:
        doc = {
            "folder": str(folder),
            "total_bytes": total,
            "artefacts": [
                {"name": e.path.name, "bytes": e.size, "written": e.mtime, "checksum": e.checksum}
                for e in items
            ],
        }
        print(json.dumps(doc, indent=2))
        return 0
    from rich.console import Console
    from rich.table import Table

    table = Table(
        title=f"compiled cache: {folder}", caption=f"{len(items)} artefacts, {_size(total)}"
    )
    for col in ("artefact", "size", "written", "checksum"):
        table.add_column(col, no_wrap=True)
    for e in items:
        when = time.strftime("%Y-%m-%d %H:%M", time.localtime(e.mtime))
        state = e.checksum if e.ok else f"[red]{e.checksum}[/red]"
        table.add_row(e.path.name, _size(e.size), when, state)
    Console(width=120).print(table)
    return 0
