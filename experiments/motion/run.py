"""The motion study: arc length, timing along a path, orientation inbetweening, IK-driven clips.

Run from the repository root (``make study-motion``):

    python experiments/motion/run.py              # everything, writes reports/motion/
    python experiments/motion/run.py --frames 30  # a quicker IK part (30 frames per clip)

Four parts, each a CSV beside the report (every number in README.md is computed from them):

1. ``arclength.csv`` — the length of two paths by one n-point Gauss–Legendre rule on m equal
   parts of every piece (n = 2, 3, 4, 5, 8; m = 1 … 64) and by the adaptive table at tolerances
   1e-4 … 1e-12: relative error against a reference (closed form for the parabola
   Q(u) = (u, u², 0); scipy ``quad`` at 1e-13 for a centripetal Catmull–Rom path) and the number
   of |Q'| evaluations.
2. ``speed.csv`` — a point driven along a Catmull–Rom path with segments of unequal length, 4 s,
   120 frames, under a constant and a sine ease-in/out velocity curve: the speed between frames
   (arc length by scipy ``quad`` / frame time) with arc-length timing (the seed's steps) and with
   naive timing u = σ(t / T), beside the velocity curve's own mean speed over each frame.
3. ``orientation.csv`` — a body turned through three key orientations: det of the interpolated
   matrix (its volume scale) and the angular speed under matrix lerp, Euler-angle lerp (ZYX), slerp
   and squad; ``orientation_uneven.csv`` — the same keys at uneven times (0, 1 and 4 s): the
   angular velocity [rad/s, world frame] of squad in time, of squad in its key parameter (keys
   taken as evenly spaced, as before), of slerp and of scipy's ``RotationSpline`` (the
   independent reference), and at the keys (``side`` = before/after) by one-sided differences.
4. ``ik_frames.csv`` — the shipped ``reach`` clip (floating humanoid, hand along a figure-eight,
   feet planted, eyes on the hand) solved by five back ends (max_iter 100), warm-started from the
   previous frame and cold from the start pose (IPOPT warm also with its ``warm_start`` option):
   per frame success, iterations, solve time, joint jump.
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
from scipy.integrate import quad
from scipy.spatial.transform import Rotation

from nlpik.experiments import metadata
from nlpik.motion.animate import animate
from nlpik.motion.arclength import arc_length_table, fixed_rule_length
from nlpik.motion.config import load_motion_config
from nlpik.motion.orientation import angular_speed, euler_lerp, interpolate_keys, matrix_lerp
from nlpik.motion.paths import motion_path
from nlpik.motion.trajectory import frame_times, path_motion
from nlpik.motion.velocity import velocity_curve
from nlpik.spatial import quat_to_matrix

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
OUT = ROOT / "reports" / "motion"
#: (label, back end, extra settings, modes): IPOPT also with its warm_start option (the barrier
#: started at mu = 1e-8 instead of 0.1, so it stays near the previous frame's solution).
SOLVERS = [
    ("sqp-gauss-newton", "sqp-gauss-newton", "", ("warm", "cold")),
    ("dls", "dls", "", ("warm", "cold")),
    ("ipopt", "ipopt", "", ("warm", "cold")),
    ("ipopt warm_start", "ipopt", ", warm_start = true", ("warm",)),
    ("zhao-badler", "zhao-badler", "", ("warm", "cold")),
    ("nlopt-lbfgs", "nlopt-lbfgs", "", ("warm", "cold")),
]
CR_POINTS = np.array(
    [[0, 0, 0], [2.0, 0, 0], [2.2, 0.3, 0], [1.5, 1.2, 0.5], [0, 1.0, 1.0], [-0.3, 0.2, 0.8]]
)


class Parabola:
    """Q(u) = (u, u², 0), length sqrt(5)/2 + asinh(2)/4."""

    breaks = np.array([0.0, 1.0])
    length = np.sqrt(5) / 2 + np.arcsinh(2) / 4

    def derivative(self, u):
        """dQ/du = (1, 2u, 0), shape ``u.shape + (3,)``."""
        u = np.asarray(u, dtype=float)
        return np.stack([np.ones_like(u), 2 * u, np.zeros_like(u)], -1)


def _quad_length(path, a=None, b=None) -> float:
    a = path.breaks[0] if a is None else a
    b = path.breaks[-1] if b is None else b
    pts = [p for p in path.breaks if a < p < b]
    return quad(
        lambda x: np.linalg.norm(path.derivative(x)),
        a,
        b,
        epsabs=1e-13,
        epsrel=1e-13,
        limit=500,
        points=pts or None,
    )[0]


# ---- 1. arc length ---------------------------------------------------------------------------
def arclength_study() -> pd.DataFrame:
    """Part 1: fixed rules and the adaptive table against the references."""
    cr = motion_path("catmull-rom", CR_POINTS)
    paths = {
        "parabola (closed form)": (Parabola(), Parabola.length),
        "Catmull-Rom, 5 pieces (quad reference)": (cr, _quad_length(cr)),
    }
    rows = []
    for name, (path, ref) in paths.items():
        for n in (2, 3, 4, 5, 8):
            for m in (1, 2, 4, 8, 16, 32, 64):
                length, evals = fixed_rule_length(path, n, m)
                rows.append(
                    {
                        "path": name,
                        "method": f"fixed, {n} points",
                        "order": n,
                        "subdivisions": m,
                        "tol": np.nan,
                        "evaluations": evals,
                        "length": length,
                        "reference": ref,
                        "rel_error": abs(length - ref) / ref,
                    }
                )
        for tol in (1e-4, 1e-6, 1e-8, 1e-10, 1e-12):
            t = arc_length_table(path, tol=tol)
            rows.append(
                {
                    "path": name,
                    "method": "adaptive, 5 points",
                    "order": 5,
                    "subdivisions": len(t.u) - 1,
                    "tol": tol,
                    "evaluations": t.evaluations,
                    "length": t.length,
                    "reference": ref,
                    "rel_error": abs(t.length - ref) / ref,
                }
            )
        if name.startswith("Catmull"):  # the inverse u(s) on the default table
            t = arc_length_table(path)
            s = np.linspace(0, t.length, 10001)
            inv = np.max(np.abs(t.distance(t.parameter(s)) - s)) / t.length
            rows.append(
                {
                    "path": name,
                    "method": "inverse u(s), default table",
                    "order": 5,
                    "subdivisions": len(t.u) - 1,
                    "tol": 1e-12,
                    "evaluations": t.evaluations,
                    "length": t.length,
                    "reference": ref,
                    "rel_error": inv,
                }
            )
    return pd.DataFrame(rows)


# ---- 2. speed along the path -----------------------------------------------------------------
def speed_study() -> pd.DataFrame:
    """Part 2: speed between frames, arc-length against naive timing."""
    path = motion_path("catmull-rom", CR_POINTS)
    rows = []
    t = frame_times(4.0, 30)
    for vname, v in (
        ("constant", velocity_curve("constant")),
        ("sine in-out", velocity_curve("sine")),
    ):
        m = path_motion(path, v, 4.0)
        mid = 0.5 * (t[1:] + t[:-1])
        for timing, u in (
            ("arc length (the seed's steps)", m.parameter(t)),
            ("naive u = sigma(t/T)", m.naive_parameter(t)),
        ):
            ds = np.array([_quad_length(path, a, b) for a, b in zip(u[:-1], u[1:], strict=False)])
            # the velocity curve's mean over each frame
            intended = np.diff(m.distance(t)) / np.diff(t)
            for k in range(len(mid)):
                rows.append(
                    {
                        "velocity": vname,
                        "timing": timing,
                        "t": mid[k],
                        "speed": ds[k] / np.diff(t)[k],
                        "intended": intended[k],
                        "mean_speed": m.length / 4.0,
                    }
                )
    return pd.DataFrame(rows)


# ---- 3. orientation ----------------------------------------------------------------------------
def orientation_study() -> pd.DataFrame:
    """Part 3: det and angular speed under four orientation inbetweens."""
    keys_r = Rotation.from_euler("ZYX", [[0, 0, 0], [150, 40, 20], [200, -30, 120]], degrees=True)
    xyzw = keys_r.as_quat()
    keys = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)
    n = 400
    t = np.linspace(0, 2.0, n + 1)  # two seconds, one key per second
    kappa = t.copy()
    methods = {
        "matrix lerp (comparison)": matrix_lerp(keys, kappa),
        "Euler lerp ZYX (comparison)": quat_to_matrix(euler_lerp(keys, kappa)),
        "slerp": quat_to_matrix(interpolate_keys(keys, kappa, "slerp")),
        "squad": quat_to_matrix(interpolate_keys(keys, kappa, "squad")),
    }
    rows = []
    dt = t[1] - t[0]
    for name, R in methods.items():
        det = np.linalg.det(R)
        w = angular_speed(R, dt)
        for k in range(n):
            rows.append(
                {
                    "method": name,
                    "t": 0.5 * (t[k] + t[k + 1]),
                    "det": 0.5 * (det[k] + det[k + 1]),
                    "angular_speed": w[k],
                }
            )
    return pd.DataFrame(rows)


#: Key times of the uneven orientation study [s]: an animator's keys are uneven.
UNEVEN_TIMES = (0.0, 1.0, 4.0)


def uneven_keys_study() -> pd.DataFrame:
    """Part 3b: angular velocity through keys at uneven times, four ways.

    Rows: ``method``, ``t`` [s], ``wx``, ``wy``, ``wz``, ``angular_speed`` [rad/s] and ``side``:
    ``curve`` for the sampled curve (central differences over 1 ms), ``before``/``after`` for
    one-sided differences (1e-6 s) at each key.
    """
    from scipy.spatial.transform import RotationSpline

    from nlpik.spatial import squad

    keys_r = Rotation.from_euler("ZYX", [[0, 0, 0], [150, 40, 20], [200, -30, 120]], degrees=True)
    keys = keys_r.as_quat(scalar_first=True)
    kt = np.array(UNEVEN_TIMES)
    spline = RotationSpline(kt, keys_r)
    curves = {
        "squad in time": lambda t: squad(keys, t, kt),
        "squad in its key parameter (before)": lambda t: squad(keys, np.interp(t, kt, [0, 1, 2])),
        "slerp": lambda t: interpolate_keys(keys, np.interp(t, kt, [0, 1, 2]), "slerp"),
        "RotationSpline (scipy, reference)": lambda t: spline(t).as_quat(scalar_first=True),
    }

    def omega(curve, a, b):
        ra = Rotation.from_quat(curve(np.atleast_1d(a)), scalar_first=True)
        rb = Rotation.from_quat(curve(np.atleast_1d(b)), scalar_first=True)
        return (rb * ra.inv()).as_rotvec() / (np.atleast_1d(b) - np.atleast_1d(a))[:, None]

    rows = []
    t = np.linspace(kt[0] + 5e-4, kt[-1] - 5e-4, 801)
    for name, curve in curves.items():
        w = omega(curve, t - 5e-4, t + 5e-4)
        for tk, wk in zip(t, w, strict=True):
            rows.append({"method": name, "t": tk, "side": "curve", **_w(wk)})
        for tk in kt:
            for side, (a, b) in (("before", (tk - 1e-6, tk)), ("after", (tk, tk + 1e-6))):
                if kt[0] <= a and b <= kt[-1]:
                    w = omega(curve, a, b)[0]
                    rows.append({"method": name, "t": tk, "side": side, **_w(w)})
    return pd.DataFrame(rows)


def _w(w) -> dict:
    return {"wx": w[0], "wy": w[1], "wz": w[2], "angular_speed": float(np.linalg.norm(w))}


# ---- 4. IK-driven clip: warm vs cold ---------------------------------------------------------
def ik_study(frames: int | None) -> pd.DataFrame:
    """Part 4: the reach clip per back end, warm and cold."""
    rows = []
    base = ROOT / "configs" / "motion_reach.toml"
    for label, solver, extra, modes in SOLVERS:
        for mode, warm in (("warm", "true"), ("cold", "false")):
            if mode not in modes:
                continue
            sets = [
                f'ik.solver="{solver}"',
                f"ik.warm={warm}",
                f"ik.settings={{max_iter = 100{extra}}}",
            ]
            if frames:
                sets.append(f"motion.fps={frames / 4.0}")
            cfg = load_motion_config(base, sets)
            t0 = time.perf_counter()
            clip = animate(cfg)
            wall = time.perf_counter() - t0
            d = clip.diagnostics
            print(
                f"  {label:20s} {mode}: {wall:5.1f} s, {int(d['ok'].sum())}/{clip.n_frames} solved",
                flush=True,
            )
            for k in range(clip.n_frames):
                rows.append(
                    {
                        "solver": label,
                        "backend": solver,
                        "mode": mode,
                        "frame": k,
                        "t": clip.times[k],
                        "ok": bool(d["ok"][k]),
                        "status": d["status"][k],
                        "iterations": int(d["iterations"][k]),
                        "solve_time": float(d["solve_time"][k]),
                        "jump": float(d["jump"][k]),
                        "error_position": float(
                            d.get("error_position", np.full(clip.n_frames, np.nan))[k]
                        ),
                    }
                )
    return pd.DataFrame(rows)


def main(argv=None) -> int:
    """Run the four parts (or only redraw) and write reports/motion."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--frames", type=int, default=None, help="frames per IK clip (default: the config's 121)"
    )
    ap.add_argument(
        "--report-only", action="store_true", help="redraw from the CSVs in reports/motion"
    )
    args = ap.parse_args(argv)
    from report import write_report  # experiments/motion/report.py

    OUT.mkdir(parents=True, exist_ok=True)
    if args.report_only:
        meta = json.loads((OUT / "meta.json").read_text())
    else:
        t0 = time.perf_counter()
        load0 = os.getloadavg()[0]
        commit, dirty = metadata.git_commit(ROOT)  # before this run rewrites reports/motion
        print("arc length ...", flush=True)
        arclength_study().to_csv(OUT / "arclength.csv", index=False)
        print("speed along the path ...", flush=True)
        speed_study().to_csv(OUT / "speed.csv", index=False)
        print("orientation ...", flush=True)
        orientation_study().to_csv(OUT / "orientation.csv", index=False)
        uneven_keys_study().to_csv(OUT / "orientation_uneven.csv", index=False)
        print("IK-driven clips ...", flush=True)
        ik_study(args.frames).to_csv(OUT / "ik_frames.csv", index=False)
        for name in ("keyframes", "reach", "snake"):  # clips for the filmstrips
            animate(load_motion_config(ROOT / "configs" / f"motion_{name}.toml")).write_frames(
                OUT / f"clip_{name}.csv"
            )
        meta = {
            "finished": metadata.now(),
            "git_commit": commit,
            "git_dirty": dirty,
            "machine": metadata.machine(),
            "versions": metadata.versions(),
            "wall_time": time.perf_counter() - t0,
            "load_before": load0,
            "load_after": os.getloadavg()[0],
            "command": "python experiments/motion/run.py"
            + (f" --frames {args.frames}" if args.frames else ""),
        }
        (OUT / "meta.json").write_text(json.dumps(meta, indent=1, default=str) + "\n")
    write_report(OUT, meta)
    print(f"wrote {OUT / 'README.md'}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(HERE))
    sys.exit(main())
