"""``nlpik batch``: one goal structure, many targets, solved in blocks and streamed to Parquet.

``nlpik batch FIGURE --goals-template pose:SITE [...] --targets FILE.parquet|csv --out
results.parquet`` (or ``--random N`` reachable targets instead of a file) builds the problem once,
solves every target (:func:`nlpik.batch.write_batch`) with a progress bar and an ETA, and writes
one row per target: the target's columns, the joints, the status and each goal's errors.  An
interrupted batch keeps its finished blocks beside ``--out``; ``--resume`` goes on from there.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from nlpik.cli.options import (
    Q_FORMS,
    add_figure_argument,
    add_figure_options,
    parse_settings,
    resolve_q_description,
)
from nlpik.errors import BatchError


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``batch`` subcommand."""
    p = sub.add_parser(
        "batch",
        help="solve many targets of one goal structure, streamed to a Parquet file",
        description="Build the IK problem of FIGURE and a goal template once, solve it for every "
        "target of --targets (a .parquet or .csv file with a column per goal number: SITE.x, "
        "SITE.y, SITE.z, SITE.qw, ... after each kind's inline form, and an optional "
        "SITE.weight) or of --random N reachable targets, and write a row per target to --out: "
        "the target's columns, q, status, success, iterations, attempts, time and each goal's "
        "errors. With auto or fastpath the compiled loop runs many targets per call and the "
        "answers do not depend on --block or --workers. Exit code 0 when the batch ran (the "
        "summary counts the targets not met), 2 on bad input, 130 when interrupted (finished "
        "blocks are kept: --resume).",
    )
    add_figure_argument(p)
    p.add_argument(
        "--goals-template",
        action="append",
        default=[],
        metavar="KIND:SITE",
        help="a goal of the structure, e.g. pose:panda_hand_tcp (repeatable, in column order)",
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--targets", type=Path, metavar="FILE", help="a .parquet or .csv target file")
    src.add_argument(
        "--random",
        type=int,
        metavar="N",
        help="N reachable targets: the FK at seeded random joints",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of --random and of the restarts")
    p.add_argument("--out", type=Path, required=True, metavar="FILE.parquet", help="results file")
    p.add_argument(
        "--solver",
        default="auto",
        metavar="NAME",
        help="back end (default: auto, the compiled fast path where it applies, else IPOPT; see "
        "'nlpik solvers')",
    )
    p.add_argument(
        "--setting",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="one solver setting "
        "(as for nlpik solve; time_limit is refused on the compiled route: its budget is "
        "max_restarts attempts)",
    )
    p.add_argument(
        "--q",
        default=None,
        metavar="Q",
        help=f"start of every target: {Q_FORMS} "
        "(default: the nearest library configuration, --starts)",
    )
    p.add_argument("--max-iter", type=int, metavar="N", help="iterations per target, all attempts")
    p.add_argument("--block", type=int, default=4096, metavar="N", help="targets per block")
    p.add_argument("--workers", type=int, default=1, metavar="N", help="processes (default 1)")
    p.add_argument(
        "--starts",
        choices=("library", "random", "shared"),
        default="library",
        help="where attempts start (default: library)",
    )
    p.add_argument(
        "--bad-rows",
        choices=("refuse", "mark"),
        default="refuse",
        help="targets with NaN/inf numbers: refuse the batch (default) or mark them",
    )
    p.add_argument("--resume", action="store_true", help="go on with an interrupted batch")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_figure_options(p)
    p.set_defaults(func=cmd_batch)


class Bar:
    """Targets done of the total with rate and ETA: a rich bar on a terminal, else nothing.
    Refreshed by the caller only (no thread: workers are forked)."""

    def __init__(self, show: bool) -> None:
        self.bar = None
        self.t0, self.done0 = time.monotonic(), None
        if show and sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self.bar = Progress(
                TextColumn("[bold]targets"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[rate]}"),
                TextColumn("ETA"),
                TimeRemainingColumn(),
                TimeElapsedColumn(),
                console=Console(file=sys.stderr),
                auto_refresh=False,
            )
            self.task = self.bar.add_task("targets", total=None, rate="")
            self.bar.start()

    def __call__(self, done: int, total: int) -> None:
        """Targets ``done`` of ``total``."""
        if self.done0 is None:
            self.done0, self.t0 = done, time.monotonic()
        if self.bar is None:
            return
        dt = time.monotonic() - self.t0
        rate = (done - self.done0) / dt if dt > 0 else 0.0
        self.bar.update(self.task, completed=done, total=total, rate=f"{rate:,.0f} solves/s")
        self.bar.refresh()

    def close(self) -> None:
        """Leave the last state on the terminal."""
        if self.bar is not None:
            self.bar.stop()


def cmd_batch(args: argparse.Namespace) -> int:
    """``nlpik batch``: solve the targets, stream the rows to --out, print the summary."""
    from nlpik.batch import table as tb
    from nlpik.batch import write_batch
    from nlpik.cli.options import figure_options, load_named_figure
    from nlpik.goals.targets import random_reachable_goals
    from nlpik.problem.builder import build_problem
    from nlpik.solvers import get_solver

    if not args.goals_template:
        raise BatchError("give the goal structure: --goals-template KIND:SITE (repeatable)")
    if args.out.suffix.lower() != ".parquet":
        raise BatchError(f"--out {args.out}: the results file is a .parquet file")
    cls = get_solver(args.solver)
    settings = parse_settings(args.setting, cls)
    if args.max_iter is not None:
        settings["max_iter"] = args.max_iter
    figure = load_named_figure(args.figure, **figure_options(args))
    slots = tb.template_slots(args.goals_template)
    first, _ = random_reachable_goals(figure, args.goals_template, args.seed)
    problem = build_problem(figure, first)
    if args.random is not None:
        if args.random < 1:
            raise BatchError(f"--random must be at least 1; got {args.random}")
        columns = tb.reachable_columns(figure, problem, slots, args.random, args.seed)
    else:
        columns = tb.read_targets(args.targets, slots)
    P, faults = tb.to_parameters(problem, slots, columns)
    if faults and args.bad_rows == "refuse":
        what = "; ".join(f"{why} in rows {rows[:10].tolist()}" for why, rows in faults.items())
        raise BatchError(f"bad targets ({what}); fix them or pass --bad-rows mark")
    q0 = None if args.q is None else resolve_q_description(args, figure)[0]
    bar = Bar(not args.quiet)
    try:
        summary = write_batch(
            problem,
            P,
            args.out,
            q0=q0,
            solver=args.solver,
            settings=settings,
            block=args.block,
            workers=args.workers,
            starts=args.starts,
            bad_rows=args.bad_rows,
            resume=args.resume,
            progress=bar,
            columns=columns,
            faults=faults,
        )
    finally:
        bar.close()
    if args.json:
        print(json.dumps(summary, indent=2, default=str))
        return 0
    rate = summary["solved_now"] / summary["wall_time"] if summary["wall_time"] > 0 else np.nan
    print(
        f"{summary['targets']} targets -> {summary['out']}: {summary['success_rate']:.2%} "
        f"solved ({', '.join(f'{v} {k}' for k, v in summary['statuses'].items())}); "
        f"{summary['solved_now']} solved now in {summary['wall_time']:.2f} s ({rate:,.0f} "
        f"solves/s, setup {summary['setup_time']:.2f} s)"
        + (f", {summary['resumed']} from an earlier run" if summary["resumed"] else "")
    )
    return 0
