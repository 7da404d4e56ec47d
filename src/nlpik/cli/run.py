"""``nlpik run`` (an experiment config → a run directory) and ``nlpik show`` (a run's summary).

``nlpik run`` with no CONFIG runs the embedded ``quickstart`` config
(``nlpik/data/quickstart.toml``). ``--resume`` continues the run in ``--out`` (with the config
stored in its run.json unless CONFIG is given); ``--dry-run`` prints the expanded cases and exits;
``--report DIR`` writes a report with :func:`nlpik.reports.write_report` at the end.
"""

from __future__ import annotations

import argparse
import json
import sys
from importlib import resources
from pathlib import Path

from nlpik.cli.options import InputFileError, input_path
from nlpik.cli.outputs import check_output_dir
from nlpik.errors import ConfigError

BUNDLED = ("quickstart",)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``run`` and ``show`` subcommands."""
    p = sub.add_parser(
        "run",
        help="run an experiment config (default: the embedded quickstart)",
        description=(
            "Expand an experiment config (TOML) into cases (figure x goal set x target x start x "
            "solver setting x repetition), run them and store results.parquet, history.parquet "
            "and run.json in --out. Without CONFIG the embedded 'quickstart' config runs."
        ),
    )
    p.add_argument(
        "config",
        nargs="?",
        metavar="CONFIG",
        help="a .toml experiment config, or the name of a bundled one (quickstart)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        dest="overrides",
        help="override a config value by dotted key path, e.g. experiment.time_limit=5, "
        "goal_sets.0.targets=3, solvers.1.settings.max_iter=50 (value parsed as TOML); repeatable",
    )
    p.add_argument(
        "--executor",
        choices=("serial", "process", "dask"),
        help="where cases run (default: the config's experiment.executor, else serial)",
    )
    p.add_argument(
        "--workers",
        type=_workers,
        metavar="N",
        help=(
            "worker processes (process, dask LocalCluster); default: the config's "
            "experiment.workers, 0 = all cores"
        ),
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDR",
        help="a Dask scheduler address, e.g. tcp://10.0.0.5:8786 (implies --executor dask)",
    )
    p.add_argument(
        "--out", type=Path, metavar="DIR", help="run directory (default: runs/<experiment name>)"
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out, running only the cases not finished",
    )
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="print the expanded cases and their count, run nothing",
    )
    p.add_argument(
        "--report", type=Path, metavar="DIR", help="write a report of the run to DIR at the end"
    )
    p.add_argument(
        "--compare",
        type=Path,
        metavar="REF_DIR",
        help="at the end, print this run's success rates and median times beside those of a "
        "reference report or run directory (one with results.parquet, e.g. reports/quickstart)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser(
        "show",
        help="summarize a run directory (success rate, times, iterations, statuses)",
        description="Per solver x figure: cases, success rate, median and p90 solve time, "
        "median iterations and the count of each status.",
    )
    p.add_argument(
        "run_dir", type=Path, metavar="RUN_DIR", help="a directory written by 'nlpik run'"
    )
    p.set_defaults(func=cmd_show)


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = -1
    if n < 0:
        raise argparse.ArgumentTypeError(
            f"must be a whole number >= 0 (0: all cores); got {text!r}"
        )
    return n


def bundled_config(name: str) -> Path:
    """Path of a config shipped in ``nlpik/data`` (``quickstart``)."""
    return Path(str(resources.files("nlpik") / "data" / f"{name}.toml"))


def config_path(arg: str | None) -> Path:
    """CONFIG as a path: a bundled name, or a file that must exist."""
    if arg is None or arg in BUNDLED:
        return bundled_config(arg or "quickstart")
    path = Path(arg)
    if not path.exists():
        hint = f"; bundled configs: {', '.join(BUNDLED)}" if not path.suffix else ""
        # a misspelt shipped name is bad input (2); a file that is not there, exit code 3
        raise (ConfigError if hint else InputFileError)(f"{path}: no such config file{hint}")
    return path


def _load(args: argparse.Namespace):
    from nlpik.experiments.config import load_config

    if args.resume and args.config is None:
        out = args.out
        if out is None:
            raise ConfigError("--resume without CONFIG needs --out DIR (the run to continue)")
        meta_path = out / "run.json"
        if not meta_path.exists():
            raise ConfigError(
                f"{out}: no run to resume (no run.json); give CONFIG to start one there"
            )
        meta = json.loads(meta_path.read_text())
        return load_config(
            meta["config_path"],
            list(meta.get("overrides", [])) + args.overrides,
            text=meta["config_given"],
        )
    return load_config(config_path(args.config), args.overrides)


def _console():
    from rich.console import Console

    return Console(width=None if sys.stdout.isatty() else 160)


def cmd_run(args: argparse.Namespace) -> int:
    """``nlpik run``: expand a config into cases, run them and write the results (and report)."""
    from nlpik.experiments.cases import expand
    from nlpik.experiments.runner import plan_table, run_experiment
    from nlpik.experiments.summary import SUMMARY_COLUMNS, read_results, summary_table

    config = _load(args)
    if args.compare is not None:
        input_path(args.compare / "results.parquet", "--compare")
    for flag, where in (("--out", args.out), ("--report", args.report)):
        if where is not None:
            check_output_dir(where, flag)
    console = _console()
    if args.dry_run:
        from nlpik.experiments.refusals import find_refusals, refusal_table

        cases = expand(config)
        refused = find_refusals(config)
        try:
            for c in cases:
                print(c.case_id)
            console.print(
                plan_table(cases, [(r.figure, r.goal_set, r.solver_label) for r in refused])
            )
            if refused:
                console.print(refusal_table(refused))
            n_refused = sum(
                1
                for c in cases
                if any(
                    (r.figure, r.goal_set, r.solver_label) == (*c.key, c.solver.label)
                    for r in refused
                )
            )
            print(
                f"{len(cases)} cases"
                + (f", {n_refused} of them refused (recorded, not run)" if refused else "")
                + " (dry run: nothing was run)"
            )
        except BrokenPipeError:  # e.g. piped into head
            sys.stderr.close()
        return 0
    executor = "dask" if args.scheduler and args.executor is None else args.executor
    out = args.out or Path("runs") / config.experiment.name
    try:
        res = run_experiment(
            config,
            out,
            executor=executor,
            workers=args.workers,
            scheduler=args.scheduler,
            resume=args.resume,
            progress=not args.quiet,
        )
    except KeyboardInterrupt:
        print(
            f"nlpik run: interrupted; finished cases are saved in {out}; continue with "
            f"nlpik run --resume --out {out}",
            file=sys.stderr,
        )
        return 130
    if res.n_done:
        results, _ = read_results(res.out, SUMMARY_COLUMNS)  # the columns it shows, not all
        console.print(summary_table(results, title=f"{config.experiment.name}: {res.n_done} cases"))
    print(
        f"{res.n_run} cases run in {res.wall_time:.1f} s; {res.n_done}/{res.n_cases} done; results "
        f"in {res.out}"
    )
    if args.report is not None:
        _report(res.out, args.report)
    if args.compare is not None:
        from nlpik.reports.reference import print_comparison

        print_comparison(res.out, args.compare)
    return 0


def _report(run_dir: Path, out: Path) -> None:
    try:
        from nlpik import reports
    except ImportError as exc:
        print(
            f"nlpik run: note: no report written (nlpik.reports cannot be imported: {exc}); "
            f"the results are in {run_dir}",
            file=sys.stderr,
        )
        return
    write = getattr(reports, "write_report", None)
    if write is None:
        print(
            f"nlpik run: note: no report written (nlpik.reports.write_report does not exist yet); "
            f"the results are in {run_dir}",
            file=sys.stderr,
        )
        return
    path = write(run_dir, out)
    print(f"report: {path or out}")


def cmd_show(args: argparse.Namespace) -> int:
    """``nlpik show``: print the summary table of a run directory."""
    from nlpik.experiments.summary import SUMMARY_COLUMNS, read_results, summary_table

    results, complete = read_results(args.run_dir, SUMMARY_COLUMNS)
    title = f"{args.run_dir}: {len(results)} cases" + (
        "" if complete else " (run not finished; from its parts)"
    )
    meta_path = args.run_dir / "run.json"
    if meta_path.exists():
        meta = json.loads(meta_path.read_text())
        title = (
            f"{meta.get('name', args.run_dir)}: {len(results)}/{meta.get('n_cases', '?')} cases"
            + ("" if complete else " (not finished)")
        )
    _console().print(summary_table(results, statuses=True, title=title))
    return 0
