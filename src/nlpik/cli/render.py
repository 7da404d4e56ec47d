"""``nlpik render`` and ``nlpik drag``: pictures and videos of a figure, and direct manipulation.

``render FIGURE -o OUT.png`` draws the figure at a pose (rest, ``--q``, ``--q-file``, ``--set``);
with goals it solves from that pose and draws start and result side by side with the goal
markers; ``--iterations -o solve.mp4`` (or ``.gif``) makes a video of the solve's iterates beside
its objective curve.  Rendering is off screen (no display needed).  ``drag FIGURE --goal ...``
opens a window with a draggable handle on each goal (it needs a display).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from nlpik.cli.options import (
    add_figure_argument,
    add_figure_options,
    add_goal_options,
    add_pose_options,
    add_solver_options,
    figure_options,
    load_named_figure,
    read_goals,
    resolve_q,
    settings_from_args,
)
from nlpik.cli.outputs import check_output
from nlpik.errors import NlpikError, SolverError


def _pose_args(p: argparse.ArgumentParser) -> None:
    add_figure_argument(p)
    add_pose_options(p, role="the pose (the start, with goals)")
    add_goal_options(p)
    add_solver_options(p)
    p.add_argument("--size", default=None, metavar="WxH", help="image or window size in pixels")
    add_figure_options(p)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``render`` and ``drag`` subcommands."""
    p = sub.add_parser(
        "render",
        help="render a figure (and a solve) to PNG, or a solve's iterates to MP4/GIF",
        description="Render FIGURE off screen at a pose (the rest pose unless --q/--q-file/"
        "--joint). With goals, solve IK from that pose (with --solver, default auto) and draw "
        "start and result side by side with the goal markers (green met, magenta missed, a "
        "legend with the errors). With --iterations, write a video (.mp4 or .gif) of the solve's "
        "iterates beside its objective curve.",
    )
    _pose_args(p)
    p.add_argument(
        "-o",
        "--out",
        required=True,
        type=Path,
        metavar="OUT",
        help="output: .png, .html (an interactive 3D view, offline), or .mp4/.gif with "
        "--iterations",
    )
    p.add_argument(
        "--iterations", action="store_true", help="a video of the solve's iterates (needs goals)"
    )
    p.add_argument(
        "--fps", type=float, default=8.0, help="frames per second of --iterations (default 8)"
    )
    p.set_defaults(func=cmd_render)

    p = sub.add_parser(
        "drag",
        help="drag goals in a window; IK follows (needs a display)",
        description="Open an interactive window with a draggable handle on each goal. Moving a "
        "handle re-solves IK warm-started from the current pose within the time budget and "
        "redraws. "
        "Keys: 1-9 select a goal, h hard/soft, n next back end, r reset, k keep (save) the pose "
        "to --save, q quit. Without a display it says so and exits with status 2.",
    )
    _pose_args(p)
    p.add_argument(
        "--budget-ms",
        type=float,
        default=20.0,
        help="time budget of one re-solve [ms] (default 20)",
    )
    p.add_argument(
        "--save",
        type=Path,
        default=Path("pose.toml"),
        metavar="FILE",
        help="where k saves the pose: .toml or .json, read by 'nlpik fk --q-file' "
        "(default pose.toml)",
    )
    p.set_defaults(func=cmd_drag)


def parse_size(text: str | None, default: tuple[int, int]) -> tuple[int, int]:
    """``"640x480"`` -> (640, 480); a one-line error otherwise."""
    from nlpik.viz.backend import VizError, check_size

    if text is None:
        return default
    w, sep, h = text.lower().partition("x")
    if not sep or not w.strip().isdigit() or not h.strip().isdigit():
        raise VizError(f"--size {text!r}: expected WIDTHxHEIGHT in pixels, e.g. 640x480")
    return check_size((int(w), int(h)))


def _goals(args: argparse.Namespace) -> list:
    if not args.goal and args.goals is None:
        return []
    soft, hard = read_goals(args)
    return [(g, False) for g in soft] + [(g, True) for g in hard]


def cmd_render(args: argparse.Namespace) -> int:
    """``nlpik render``: a PNG of a pose, of a solve's start and result, or a solve video."""
    from nlpik.viz.backend import VizError

    suffix = args.out.suffix.lower()
    want = (".mp4", ".gif") if args.iterations else (".png", ".html")
    if suffix not in want:
        hint = (
            ""
            if args.iterations or suffix not in (".mp4", ".gif")
            else " (a video is made with --iterations)"
        )
        raise VizError(
            f"-o {args.out}: expected {' or '.join(want)}; got {suffix or 'no suffix'!r}{hint}"
        )
    check_output(args.out, "-o")
    figure = load_named_figure(args.figure, **figure_options(args))
    q = resolve_q(args, figure)
    pairs = _goals(args)
    if args.iterations and not pairs:
        raise VizError("--iterations draws a solve: give goals with --goal or --goals")
    if not pairs and suffix == ".html":
        from nlpik.viz.html_view import write_view_html

        write_view_html(figure, args.out, q, title=figure.name)
        print(f"wrote {args.out}")
        return 0
    if not pairs:
        from nlpik.viz.image import render_image, save_png

        save_png(
            render_image(figure, q, size=parse_size(args.size, (640, 480)), caption=figure.name),
            args.out,
        )
        print(f"wrote {args.out}")
        return 0
    return _render_solve(args, figure, q, pairs)


def _render_solve(args: argparse.Namespace, figure, q0, pairs) -> int:
    from nlpik.problem.builder import build_problem
    from nlpik.solvers import resolve_settings, solve
    from nlpik.solvers.base import check_takes, get_solver

    solver = args.solver
    settings = settings_from_args(args, get_solver(solver))
    settings["history_q"] = bool(args.iterations)
    problem = build_problem(
        figure, [g for g, h in pairs if not h], constraints=[g for g, h in pairs if h]
    )
    cls = get_solver(solver)
    ok, why = cls.available()
    if not ok:
        raise SolverError(f"solver {cls.name!r} is not available here: {why}")
    check_takes(cls(), problem, resolve_settings(cls, settings))
    result = solve(problem, solver, settings, q0=q0)
    goals = problem.goals_at()
    line = (
        f"{solver}: {result.status.value} in {result.iterations} iterations, "
        f"{result.solve_time * 1e3:.1f} ms, objective {result.objective:.3g}"
    )
    print(line)
    if args.iterations:
        from nlpik.viz.video import write_solve_video

        write_solve_video(
            figure,
            result.history,
            goals,
            args.out,
            fps=args.fps,
            size=parse_size(args.size, (960, 480)),
            tolerances=problem.tolerances,
            title=f"{solver}  ",
        )
    elif args.out.suffix.lower() == ".html":
        from nlpik.viz.html_view import write_view_html

        write_view_html(
            figure, args.out, result.q, goals, title=line, tolerances=problem.tolerances
        )
    else:
        from nlpik.viz.image import render_pair, save_png

        save_png(
            render_pair(
                figure,
                q0,
                result.q,
                goals,
                parse_size(args.size, (1280, 480)),
                captions=("start", f"result: {line}"),
                tolerances=problem.tolerances,
            ),
            args.out,
        )
    print(f"wrote {args.out}")
    return 0


def cmd_drag(args: argparse.Namespace) -> int:
    """``nlpik drag``: the interactive window (needs a display)."""
    from nlpik.viz.backend import VizError, has_display

    if not has_display():  # before anything is built: say it at once
        raise VizError(
            "nlpik drag needs a display (DISPLAY/WAYLAND_DISPLAY is not set); "
            "use 'nlpik render' for pictures without one"
        )
    from nlpik.solvers import get_solver
    from nlpik.viz.drag import DragSession
    from nlpik.viz.viewer import KEYS, run_drag_window

    if not args.budget_ms > 0:
        raise NlpikError(f"--budget-ms must be > 0; got {args.budget_ms}")
    figure = load_named_figure(args.figure, **figure_options(args))
    q = resolve_q(args, figure)
    session = DragSession(
        figure,
        _goals(args),
        solver=args.solver,
        budget=args.budget_ms / 1e3,
        q0=q,
        settings=settings_from_args(args, get_solver(args.solver)),
    )
    session.resolve()
    print("keys: " + "; ".join(f"{k} {v}" for k, v in KEYS.items()))
    run_drag_window(session, parse_size(args.size, (800, 600)), args.save)
    return 0
