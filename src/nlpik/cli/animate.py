"""``nlpik animate``: a motion config to video, BVH and a frames table.

``nlpik animate CONFIG.toml -o OUT.mp4|OUT.gif [--bvh OUT.bvh] [--frames OUT.parquet] [--fps N]``

Builds the clip of a motion config (keyframed or IK-driven, see docs/motion.md) with a progress
bar over the frames, writes the requested outputs and prints a summary: frames, IK successes
and failed frames, the largest joint jump, time per frame.  With no CONFIG the embedded
``reach`` config runs (``nlpik/data/motion_reach.toml``); ``keyframes``, ``reach`` and
``snake`` name the shipped ones.  Exit code 0, or 1 when some frame's IK failed (the outputs are
written all the same, the failures flagged), 2 on bad input.
"""

from __future__ import annotations

import argparse
import sys
import time
from contextlib import nullcontext
from importlib import resources
from pathlib import Path

from nlpik.cli.options import InputFileError
from nlpik.cli.outputs import check_output, write_outputs
from nlpik.errors import ConfigError

BUNDLED = ("keyframes", "reach", "snake")
DEFAULT = "reach"


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``animate`` subcommand."""
    p = sub.add_parser(
        "animate",
        help="animate a figure from a motion config (keyframes or IK along paths) to video/BVH",
        description="Inbetween keyframes along motion paths with velocity curves, or solve IK per "
        "frame with "
        "goals moving along paths, and write the clip as video (MP4/GIF), BVH and a Parquet/CSV "
        "table of joint frames. Without CONFIG the embedded 'reach' config runs; 'keyframes', "
        "'reach' and 'snake' name the shipped configs. Exit code 1 when some frame's IK failed.",
    )
    p.add_argument(
        "config",
        nargs="?",
        metavar="CONFIG",
        help=f"a motion .toml config, or a shipped one: {', '.join(BUNDLED)} (default {DEFAULT})",
    )
    p.add_argument(
        "-o",
        "--out",
        type=Path,
        metavar="OUT.mp4|OUT.gif",
        help="the video to write (default runs/motion/<name>.gif)",
    )
    p.add_argument("--no-video", action="store_true", help="write no video")
    p.add_argument("--bvh", type=Path, metavar="OUT.bvh", help="also write the clip as BVH")
    p.add_argument(
        "--frames",
        type=Path,
        metavar="OUT.parquet|OUT.csv",
        help="also write the joint frames and per-frame diagnostics as a table",
    )
    p.add_argument(
        "--fps",
        type=float,
        metavar="N",
        help="frames per second (default: the config's motion.fps)",
    )
    p.add_argument(
        "--solver",
        metavar="NAME",
        help="IK back end of an IK-driven config (default: the config's ik.solver, whose "
        "default is auto; see 'nlpik solvers')",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        dest="overrides",
        help="override a config value by dotted key path, e.g. motion.duration=2 or ik.solver=dls "
        "(value parsed as TOML); repeatable",
    )
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=cmd_animate)


def bundled_motion(name: str) -> Path:
    """Path of a shipped motion config (``keyframes``, ``reach``, ``snake``)."""
    return Path(str(resources.files("nlpik") / "data" / f"motion_{name}.toml"))


def motion_config_path(arg: str | None) -> Path:
    """CONFIG as a path: a shipped name, or a file that must exist."""
    if arg is None or arg in BUNDLED:
        return bundled_motion(arg or DEFAULT)
    path = Path(arg)
    if not path.exists():
        hint = f"; shipped motion configs: {', '.join(BUNDLED)}" if not path.suffix else ""
        # a misspelt shipped name is bad input (2); a file that is not there, exit code 3
        raise (ConfigError if hint else InputFileError)(f"{path}: no such motion config file{hint}")
    return path


def _outputs(args: argparse.Namespace, name: str) -> Path | None:
    """The video path (None: no video); every requested output checked before any frame.

    Formats, folders that exist and can be written (the default video folder is made), and for
    a video that this machine can render off screen and encode its format."""
    from nlpik.motion.clip import FRAME_FORMATS
    from nlpik.motion.video import VIDEO_FORMATS

    if args.fps is not None and not args.fps > 0:
        raise ConfigError(
            f"--fps: must be a positive number of frames per second; got {args.fps:g}"
        )
    default = args.out is None
    video = None if args.no_video else (args.out or Path("runs") / "motion" / f"{name}.gif")
    if video is not None:
        check_output(video, "-o", VIDEO_FORMATS, made=default)
        from nlpik.viz.backend import require_rendering
        from nlpik.viz.video import check_video_writer

        require_rendering()
        check_video_writer(video)
    if args.bvh is not None:
        check_output(args.bvh, "--bvh", (".bvh",))
    if args.frames is not None:
        check_output(args.frames, "--frames", FRAME_FORMATS)
    return video


def cmd_animate(args: argparse.Namespace) -> int:
    """Run ``nlpik animate``: 0 when every frame is as asked, 1 when some IK frame failed."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from nlpik.motion.animate import animate
    from nlpik.motion.config import load_motion_config

    path = motion_config_path(args.config)
    config = load_motion_config(path, args.overrides)
    if args.solver is not None:
        if config.mode != "ik":
            raise ConfigError(
                f"--solver applies to IK-driven configs (with [ik]); {path} is keyframed"
            )
        config = load_motion_config(path, [*args.overrides, f'ik.solver="{args.solver}"'])
    video = _outputs(args, config.name)
    console = Console(stderr=True, width=None if sys.stderr.isatty() else 120)
    t0 = time.perf_counter()
    kind = "IK" if config.mode == "ik" else "inbetweening"
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
        disable=args.quiet,
        transient=False,
    ) as bar:
        task = bar.add_task(f"{config.name}: {kind}", total=None)

        def progress(k, n, result):
            bar.update(task, total=n, completed=k + 1)

        clip = animate(config, fps=args.fps, progress=progress)
    wall = time.perf_counter() - t0
    # the data first (cheap, and what the solving made), the video last; each written whole, and
    # a failure of one leaves the others written
    jobs = []
    if args.frames is not None:
        jobs.append((f"frames {args.frames}", lambda: clip.write_frames(args.frames)))
    if args.bvh is not None:
        jobs.append((f"BVH {args.bvh}", lambda: clip.write_bvh(args.bvh)))
    if video is not None:
        from nlpik.motion.video import write_clip_video

        v = config.video

        def render() -> None:
            busy = f"rendering {clip.n_frames} frames to {video} ..."
            with nullcontext() if args.quiet else console.status(busy):
                write_clip_video(
                    clip, video, fps=args.fps, size=v.size, elev=v.elev, azim=v.azim, trail=v.trail
                )

        jobs.append((f"video {video}", render))
    s = clip.summary()
    print(summary_text(s, config.mode, wall))
    for note in clip.notes:
        print(f"note: {note}")
    written = write_outputs(jobs)
    for w in written:
        print(f"wrote {w}")
    return 1 if s.get("failed_frames") else 0


def summary_text(s: dict, mode: str, wall: float) -> str:
    """The printed summary of a clip's :meth:`~nlpik.motion.clip.Clip.summary`."""
    lines = [
        f"{s['name']}: {s['frames']} frames of {s['figure']} ({s['dof']} DoF), "
        f"{s['duration']:g} s at "
        f"{s['fps']:.3g} fps; made in {wall:.2f} s ({1e3 * wall / s['frames']:.2f} ms per frame)"
    ]
    if mode == "ik":
        failed = s["failed_frames"]
        lines.append(
            f"IK: {s['ik_successes']}/{s['frames']} frames solved; "
            f"median {s['median_iterations']:g} "
            f"iterations, {1e3 * s['median_solve_time']:.2f} ms per solve (total "
            f"{s['total_solve_time']:.2f} s)"
        )
        if failed:
            shown = ", ".join(map(str, failed[:20])) + (" ..." if len(failed) > 20 else "")
            lines.append(f"IK FAILED on {len(failed)} frame(s): {shown}")
    else:
        lines.append(
            f"clamped to joint limits: {s['clamped_frames']} frame(s), "
            f"largest {s['largest_clamp']:.3g}"
        )
    lines.append(
        f"largest joint jump between frames: {s['largest_jump']:.3g} rad or m "
        f"(frame {s['largest_jump_frame']})"
    )
    return "\n".join(lines)
