"""``nlpik demo``: pose the humanoid, print some end effectors, render the rest and a waving
pose side by side."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from nlpik.cli.fk import site_frames, vec_text
from nlpik.cli.options import add_figure_options, apply_sets, figure_options, load_named_figure


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``demo`` subcommand."""
    p = sub.add_parser(
        "demo",
        help="pose the humanoid, print end effectors, render the poses",
        description="Build the humanoid, run FK at the rest pose and a wave, print "
        "the 9D end effector of some sites and render both poses side "
        "by side (off screen, pyvista).",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("reports/demo"),
        metavar="DIR",
        help="directory for the PNG (default: reports/demo)",
    )
    add_figure_options(p, files=False)
    p.set_defaults(func=cmd_demo)


DEMO_SITES = ("head_top", "left_hand", "right_hand", "left_foot")


def demo_poses(figure) -> dict[str, np.ndarray]:
    """The demo's joint vectors: the rest pose and a wave (left arm up, right elbow bent, a
    step)."""
    wave = apply_sets(
        figure.rest,
        figure,
        [
            "left_shoulder[1]=80deg",
            "left_elbow=-30deg",
            "right_shoulder[0]=-45deg",
            "right_elbow=-90deg",
            "left_hip[0]=-30deg",
            "left_knee=40deg",
            "neck[2]=20deg",
        ],
    )
    return {"rest": figure.rest.copy(), "wave": wave}


def cmd_demo(args: argparse.Namespace) -> int:
    """``nlpik demo``: print the humanoid's end effectors in demonstration poses, render a PNG."""
    from nlpik.viz.image import render_pair, save_png

    figure = load_named_figure("humanoid", **figure_options(args))
    poses = demo_poses(figure)
    print(f"{figure!r}")
    for pose, q in poses.items():
        frames = site_frames(figure, q, list(DEMO_SITES))
        print(f"\npose {pose!r}: 9D end effector e = (position [m], x-axis, y-axis)")
        for n, f in frames.items():
            e = f["e9"]
            print(f"  {n:<11} p={vec_text(e[:3])}  x={vec_text(e[3:6])}  y={vec_text(e[6:])}")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "humanoid_poses.png"
    save_png(
        render_pair(
            figure,
            poses["rest"],
            poses["wave"],
            size=(1100, 550),
            captions=(f"{figure.name}: rest", f"{figure.name}: wave"),
        ),
        path,
    )
    print(f"\nwrote {path} (rendered off screen; 'nlpik render' draws any figure, pose and goals)")
    return 0
