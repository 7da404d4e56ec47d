"""Drag rate: events per second of ``nlpik drag``'s callback (re-solve + redraw), off screen.

Run from the repository root (``make study-drag_rate``)::

    python experiments/drag_rate/run.py              # 200 events per back end
    python experiments/drag_rate/run.py --events 50  # a quicker look

The humanoid (50 DoF) with five goals, as in experiments/direct_manipulation: the right hand's
9D pose is dragged around a 0.2 m circle in the frontal plane while the left hand and both feet
hold their poses and the eyes aim at a point.  Every event is what the window's sphere-widget
callback does, :meth:`nlpik.viz.viewer.DragView.on_handle`: move the handle, re-solve warm-started
from the current pose within the 20 ms budget, pose the meshes and goal markers, render the
frame (off screen, EGL; without multisampling, as the drag window draws; one run with 8× MSAA,
as images are drawn).  ``readback`` events also read the pixels back (what an image or video
frame costs on top).  Each back end is prepared, and one frame rendered, before the timed events;
the configurations take turns in blocks of 20 events, so a change in the shared machine's load
falls on all of them alike.

Writes ``reports/drag_rate/events.csv`` (one row per event: times in ms, success, goal errors),
``meta.json`` (commit, machine, versions, load) and ``README.md`` (medians and events per second
computed from those; ``--report-only`` rewrites it from them).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from nlpik.experiments import metadata
from nlpik.figure import builtin_figure
from nlpik.goals import AimGoal, PoseGoal
from nlpik.kinematics import kinematics
from nlpik.viz.drag import DragSession
from nlpik.viz.image import Renderer
from nlpik.viz.viewer import DragView

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "reports" / "drag_rate"
BUDGET = 0.020  # [s] per re-solve, nlpik drag's default
BLOCK = 20  # events per turn of each configuration
#: (back end, window size, anti-aliasing, read the pixels back)
RUNS = [
    ("dls", (640, 480), False, False),
    ("dls", (640, 480), True, False),
    ("dls", (800, 600), False, False),
    ("dls", (640, 480), False, True),
    ("sqp-gauss-newton", (640, 480), False, False),
    ("ipopt", (640, 480), False, False),
    ("zhao-badler", (640, 480), False, False),
    ("nlopt-lbfgs", (640, 480), False, False),
]


def goals_and_path(n: int):
    """The five goals at a base pose and the ``n`` handle positions of the dragged hand."""
    from nlpik.problem import build_problem
    from nlpik.solvers import solve

    fig = builtin_figure("humanoid")
    kin = kinematics(fig)
    s = fig.site_index

    def pose_at(site, q):
        P, R = kin.sites(q)
        return PoseGoal(site, tuple(P[s[site]]), tuple(R[s[site]][:, 0]), tuple(R[s[site]][:, 1]))

    hold = [
        pose_at("left_hand", fig.rest),
        pose_at("left_foot", fig.rest),
        pose_at("right_foot", fig.rest),
        AimGoal("eyes", (2.0, 0.0, 1.7)),
    ]
    from nlpik.goals import PositionGoal

    base = solve(
        build_problem(fig, [PositionGoal("right_hand", (0.35, -0.25, 1.15))] + hold), "ipopt"
    )
    if not base.success:
        raise RuntimeError(f"base pose not found: {base.status}")
    hand = pose_at("right_hand", base.q)
    centre = np.asarray(hand.target) - 0.2 * np.array([0.0, 1.0, 0.0])
    phi = 2 * np.pi * np.arange(1, n + 1) / n
    path = centre + 0.2 * np.stack([np.zeros(n), np.cos(phi), np.sin(phi)], axis=1)
    return fig, [hand] + hold, base.q, path


class Run:
    """One configuration: a session and an off-screen renderer, ready for events."""

    def __init__(self, solver: str, size, aa: bool, readback: bool, fig, goals, q_base) -> None:
        self.key = {
            "solver": solver,
            "size": f"{size[0]}x{size[1]}",
            "msaa": aa,
            "readback": readback,
        }
        self.session = DragSession(fig, goals, solver=solver, budget=BUDGET, q0=q_base)
        self.session.resolve()  # prepares the back end (setup is not an event)
        self.renderer = Renderer(
            fig, size, self.session.pairs, poses=np.stack([fig.rest, q_base]), anti_aliasing=aa
        )
        self.view = DragView(self.session, self.renderer)
        self.view.redraw()
        self.renderer.image()

    def event(self, k: int, point) -> dict:
        """Move the handle to ``point`` as the window would; the event's row of times."""
        t0 = time.perf_counter()
        result = self.view.on_handle(point, 0)
        if self.key["readback"]:
            self.renderer.image()
        total = time.perf_counter() - t0
        wall = self.session.wall_time
        return {
            **self.key,
            "event": k,
            "total_ms": total * 1e3,
            "resolve_ms": wall * 1e3,
            "solve_ms": result.solve_time * 1e3,
            "redraw_ms": (total - wall) * 1e3,
            "iterations": result.iterations,
            "success": bool(result.success),
            "err_position": result.max_error("position"),
            "err_orientation": result.max_error("orientation"),
        }


INTRO = (
    "Each event is what the window's handle callback does (`DragView.on_handle`): set the "
    "dragged goal's target, re-solve warm-started from the current pose within a 20 ms budget, "
    "pose the meshes and markers, render the frame off screen (EGL, Mesa llvmpipe: software "
    "rendering). The humanoid (50 DoF) with five goals: the right hand's 9D pose dragged around "
    "a 0.2 m circle in {events} steps while the left hand and feet hold their poses and the eyes "
    "aim. *Median* events/s is 1 / the median event time, *p10* 1 / its 10th percentile (the "
    "events least slowed by the other sessions on the machine); *overall* is events / their "
    "summed time. *Redraw* is the event time less the re-solve (posing, markers, render; with "
    "read-back also copying the pixels out). The configurations take turns in blocks of 20 "
    "events. Aim: at least 30 events/s. Setup: "
    "[experiments/drag_rate](../../experiments/drag_rate/README.md)."
)
HEADER = (
    "| back end | window [px] | 8× MSAA | pixels read back | events/s (median) | "
    "events/s (p10) | events/s (overall) | median total [ms] | p10 total [ms] | "
    "p90 total [ms] | median re-solve [ms] | median redraw [ms] | solved |"
)


def render_figure(n: int) -> str:
    """Render the humanoid at rest and at the drag's base pose with its five goals into
    ``figure-humanoid.png``; the Markdown that shows it (or a note where rendering fails)."""
    from nlpik.viz import render_pair, rendering_problem, save_png

    why = rendering_problem()
    if why:
        return f"(The figure is not rendered here: {why}.)"
    fig, goals, q_base, _ = goals_and_path(n)
    img = render_pair(
        fig,
        fig.rest,
        q_base,
        goals,
        captions=("rest pose", "base pose, goals met"),
    )
    save_png(img, OUT / "figure-humanoid.png")
    return "![the humanoid at rest and at the base pose of the drag](figure-humanoid.png)"


def report(df: pd.DataFrame, meta: dict) -> str:
    """The README from the events table (every number is a statistic of events.csv)."""
    g = df.groupby(["solver", "size", "msaa", "readback"], sort=False)
    lines = [HEADER, "|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for (solver, size, aa, rb), t in g:
        lines.append(
            f"| {solver} | {size} | {'yes' if aa else 'no'} | {'yes' if rb else 'no'} | "
            f"{1e3 / t.total_ms.median():.0f} | {1e3 / t.total_ms.quantile(0.1):.0f} | "
            f"{len(t) / (t.total_ms.sum() / 1e3):.0f} | {t.total_ms.median():.1f} | "
            f"{t.total_ms.quantile(0.1):.1f} | "
            f"{t.total_ms.quantile(0.9):.1f} | {t.resolve_ms.median():.1f} | "
            f"{t.redraw_ms.median():.1f} | {int(t.success.sum())} / {len(t)} |"
        )
    base = df[(df.solver == "dls") & (df["size"] == "640x480") & ~df.msaa & ~df.readback]
    share = base.redraw_ms.median() / base.total_ms.median()
    per_solver = df[(df["size"] == "640x480") & ~df.msaa & ~df.readback].groupby("solver")
    med = per_solver.resolve_ms.median()
    lo, hi, lo_name, hi_name = med.min(), med.max(), med.idxmin(), med.idxmax()
    m, v = meta["machine"], meta["versions"]
    dirty = " (with uncommitted changes)" if meta["dirty"] else ""
    return "\n".join(
        [
            "# Drag rate: events per second of nlpik drag's callback, off screen",
            "",
            INTRO.format(events=meta["events"]),
            "",
            render_figure(meta["events"]),
            "",
            *lines,
            "",
            f"Reading: with dls at 640×480 the redraw is {share:.0%} of an event's median time. "
            f"Median re-solves range from {lo:.1f} ms ({lo_name}) to {hi:.1f} ms ({hi_name}): "
            "for the fast warm-started back ends the rate is set by software rasterisation, "
            "which grows with the pixel count and with multisampling (no GPU was available to "
            "measure); IPOPT's re-solve overruns the 20 ms budget.",
            "",
            f"Command: `python experiments/drag_rate/run.py --events {meta['events']}` at commit "
            f"`{meta['commit']}`{dirty}, {meta['date']}. "
            "Raw data: [events.csv](events.csv) (one row per event).",
            "",
            f"Machine: {m['cpu']}, {m['nproc']} cores, {m['memory_gb']} GB, {m['platform']}; "
            f"load average {m['loadavg']} at the start, "
            f"{meta['loadavg_end']} at the end (above about 1, other processes shared the two "
            "cores), serial, "
            f"one process. Python {v['python']}, casadi {v['casadi']}, pyvista {meta['pyvista']}, "
            f"VTK {meta['vtk']}.",
            "",
        ]
    )


def main(argv=None) -> int:
    """Run every configuration on the same handle path; write events.csv and the README."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument(
        "--report-only",
        action="store_true",
        help="rewrite the README from events.csv and meta.json",
    )
    ap.add_argument(
        "--events", type=int, default=200, help="handle moves per back end (default 200)"
    )
    args = ap.parse_args(argv)
    if args.report_only:
        meta = json.loads((OUT / "meta.json").read_text())
        (OUT / "README.md").write_text(
            report(pd.read_csv(OUT / "events.csv"), meta), encoding="utf-8"
        )
        print(f"wrote {OUT / 'README.md'}")
        return 0
    import pyvista
    import vtk

    fig, goals, q_base, path = goals_and_path(args.events)
    commit, dirty = metadata.git_commit(ROOT)
    meta = {
        "events": args.events,
        "commit": (commit or "unknown")[:10],
        "dirty": dirty,
        "date": metadata.now(),
        "machine": metadata.machine(),
        "versions": metadata.versions(),
        "pyvista": pyvista.__version__,
        "vtk": vtk.vtkVersion.GetVTKVersion(),
    }
    runs = [Run(*r, fig, goals, q_base) for r in RUNS]
    rows = []
    t = time.perf_counter()
    # Interleaved in blocks: a change of the shared machine's load falls on every run alike,
    # while each block keeps one GL context current (switching contexts per event costs time).
    for start in range(0, len(path), BLOCK):
        for r in runs:
            rows += [r.event(k, path[k]) for k in range(start, min(start + BLOCK, len(path)))]
    for r in runs:
        r.renderer.close()
    df = pd.DataFrame(rows)
    meta["loadavg_end"] = [round(x, 2) for x in os.getloadavg()]
    print(f"{len(rows)} events in {time.perf_counter() - t:.1f} s")
    for key, g in df.groupby(["solver", "size", "msaa", "readback"], sort=False):
        print(
            f"{' '.join(map(str, key)):>36}: {1e3 / g.total_ms.median():4.0f} events/s "
            f"(median {g.total_ms.median():.1f} ms, re-solve {g.resolve_ms.median():.1f} ms)"
        )
    OUT.mkdir(parents=True, exist_ok=True)
    df.to_csv(OUT / "events.csv", index=False, float_format="%.6g")
    (OUT / "meta.json").write_text(json.dumps(meta, indent=2) + "\n")
    (OUT / "README.md").write_text(report(df, meta), encoding="utf-8")
    print(f"wrote {OUT / 'events.csv'} and {OUT / 'README.md'}")
    return 0


if __name__ == "__main__":
    os.environ.setdefault("MPLBACKEND", "Agg")
    sys.exit(main())
