"""``nlpik report RUN_DIR``: Markdown + HTML report (tables and plots) of a run directory."""

from __future__ import annotations

import argparse
from pathlib import Path

from nlpik.cli.options import input_path
from nlpik.cli.outputs import check_output_dir
from nlpik.errors import NlpikError


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``report`` subcommand."""
    p = sub.add_parser(
        "report",
        help="write the Markdown/HTML report of a run directory",
        description=(
            "Read a run directory written by 'nlpik run' (results.parquet, history.parquet, "
            "run.json; or the parts/ of an unfinished run) and write README.md with PNG/SVG plots "
            "beside it and a self-contained report.html: versions, machine, settings and "
            "tolerances, success rates with Wilson intervals, shifted geometric mean times, "
            "status counts, performance profiles, scaling and convergence plots."
        ),
    )
    p.add_argument(
        "run_dir", metavar="RUN_DIR", type=Path, help="the run directory ('nlpik run --out DIR')"
    )
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="DIR",
        help="output directory (default: reports/<run name>)",
    )
    p.add_argument(
        "--format",
        default="md,html",
        metavar="md,html",
        help="comma-separated formats: md (README.md), html (report.html); default both",
    )
    p.add_argument(
        "--shift-ms",
        type=float,
        default=None,
        metavar="MS",
        help="shift of the geometric mean of times [ms] (default: the config's [report] shift, "
        "else 1 %% of the 10th percentile of the study's successful solve times)",
    )
    p.add_argument(
        "--penalty",
        type=float,
        default=None,
        metavar="S",
        help="time [s] every failed solve counts at, >= the study's time limit (default: the "
        "config's [report] penalty, else the study's time limit)",
    )
    p.add_argument(
        "--failures",
        choices=("time_limit", "measured"),
        default="time_limit",
        help="failed solves count at the study's penalty (default) or at their measured time",
    )
    p.add_argument("--dpi", type=int, default=110, help="PNG resolution (default 110)")
    p.add_argument(
        "--no-svg", action="store_true", help="write the plots as PNG only (smaller reports)"
    )
    p.add_argument(
        "--no-data",
        action="store_true",
        help="do not write the data beside the report (by default results.parquet, run.json and "
        "history.parquet, a documented subset when large, so that its numbers can be checked)",
    )
    p.add_argument(
        "--figures-only",
        action="store_true",
        help="redraw only the rendered figures (rest and solved poses) of the report already in "
        "--out (default RUN_DIR), in README.md and report.html; every other line stays as it was",
    )
    p.set_defaults(func=cmd_report)


def parse_formats(text: str) -> tuple[str, ...]:
    """``"md,html"`` -> ("md", "html"); unknown or empty is an error naming the valid ones."""
    from nlpik.reports.report import FORMATS
    from nlpik.reports.run_data import ReportError

    items = tuple(dict.fromkeys(t.strip().lower() for t in text.split(",") if t.strip()))
    bad = [t for t in items if t not in FORMATS]
    if bad or not items:
        raise ReportError(
            f"--format {text!r}: unknown format(s) {', '.join(bad) or '(none given)'}; "
            f"valid: {', '.join(FORMATS)}"
        )
    return items


def cmd_report(args: argparse.Namespace) -> int:
    """``nlpik report``: write the report of a run directory."""
    from nlpik.reports.report import write_report

    input_path(args.run_dir, "RUN_DIR")
    if args.figures_only:
        from nlpik.reports.redraw import redraw_figures

        for path in redraw_figures(args.run_dir, args.out or args.run_dir):
            print(f"wrote {path}")
        return 0
    if args.out is not None:
        check_output_dir(args.out, "--out")
    formats = parse_formats(args.format)
    if args.shift_ms is not None and not args.shift_ms > 0:
        raise NlpikError(f"--shift-ms must be > 0 [ms]; got {args.shift_ms}")
    if args.penalty is not None and not args.penalty > 0:
        raise NlpikError(f"--penalty must be > 0 [s]; got {args.penalty}")
    if args.dpi <= 0:
        raise NlpikError(f"--dpi must be positive; got {args.dpi}")
    out = write_report(
        args.run_dir,
        args.out,
        formats,
        svg=not args.no_svg,
        shift=None if args.shift_ms is None else args.shift_ms / 1e3,
        failures=args.failures,
        penalty=args.penalty,
        dpi=args.dpi,
        data=not args.no_data,
    )
    names = {"md": "README.md", "html": "report.html"}
    for f in formats:
        print(f"wrote {out / names[f]}")
    images = sorted(p.name for p in out.glob("*.png"))
    print(f"plots in {out}: {', '.join(images) or '(none)'}")
    return 0
