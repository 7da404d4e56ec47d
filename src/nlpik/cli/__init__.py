"""The ``nlpik`` command.  Each subcommand lives in its own module with a ``register(sub)``
function that adds its parser and sets ``func`` to a handler ``(args) -> int``.
"""

from __future__ import annotations

import argparse
import importlib
import sys

import nlpik
from nlpik.errors import NlpikError

# Modules that contribute subcommands, in the order ``nlpik --help`` lists them.
_COMMAND_MODULES = (
    "nlpik.cli.figures",  # figures, fk
    "nlpik.cli.solve",  # solvers, solve
    "nlpik.cli.run",  # run, show
    "nlpik.cli.report",  # report
    "nlpik.cli.render",  # render, drag
)


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every available subcommand."""
    parser = argparse.ArgumentParser(
        prog="nlpik",
        description="Inverse kinematics as nonlinear programming (after Zhao & Badler 1994).",
    )
    parser.add_argument("--version", action="version", version=f"nlpik {nlpik.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue  # not written yet
            raise
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point: parse ``argv`` and run the subcommand; errors print one clear line."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except NlpikError as exc:
        print(f"nlpik {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"nlpik {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
