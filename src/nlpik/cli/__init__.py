"""The ``nlpik`` command.  Each subcommand lives in its own module with a ``register(sub)``
function that adds its parser and sets ``func`` to a handler ``(args) -> int``.
"""

from __future__ import annotations

import argparse
import sys

import nlpik
from nlpik.cli import animate, batch, cache, demo, figures, fk, render, report, run, solve
from nlpik.errors import NlpikError

#: Exit codes of every subcommand (``nlpik --help`` lists them).
EXIT_CODES = {
    0: "success",
    1: (
        "the command ran but its goals were not met (nlpik solve; nlpik animate: a frame's IK "
        "failed)"
    ),
    2: (
        "bad input or usage: one line names the file, the place (key path, element or line) and "
        "the cause"
    ),
    3: "a file or directory could not be read or written (the operating system's reason)",
    130: "interrupted (Ctrl-C); finished cases of a run are kept (nlpik run --resume)",
}

# Modules that contribute subcommands, in the order ``nlpik --help`` lists them.
COMMAND_MODULES = (
    figures,  # figures
    fk,  # fk
    demo,  # demo
    solve,  # solvers, solve
    batch,  # batch
    run,  # run, show
    report,  # report
    animate,  # animate
    render,  # render, drag
    cache,  # cache
)


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every available subcommand."""
    parser = argparse.ArgumentParser(
        prog="nlpik",
        allow_abbrev=False,
        description="Inverse kinematics as nonlinear programming (after Zhao & Badler 1994).",
        epilog="exit codes: " + "; ".join(f"{code} {what}" for code, what in EXIT_CODES.items()),
    )
    parser.add_argument("--version", action="version", version=f"nlpik {nlpik.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMAND_MODULES:
        module.register(sub)
    for command in sub.choices.values():  # --set is not taken as the start of --setting
        command.allow_abbrev = False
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
        return 3 if isinstance(exc, OSError) else 2
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"nlpik {args.command}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print(f"nlpik {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
