"""Whole-body study: the floating humanoid reaching across, into and far in front of its body,
without and with balance and self-collision constraints, per back end.

Run from the repository root (``make study-whole_body``):

    python experiments/whole_body/run.py                # targets, the run, the report
    python experiments/whole_body/run.py --report-only  # the report again from its committed data
    timeout 700 python experiments/whole_body/run.py    # a long run in parts: killed on time,
    python experiments/whole_body/run.py --resume       # ... continued where it stopped

1. ``targets.py`` writes the target files; ``config.toml`` runs through the experiment runner
   into ``runs/whole_body`` (serial; the fast path's step compiled once, its build time apart);
2. every returned pose's geometry is recomputed independently of the goals' own code: the hand's
   and feet's errors from the FK, the centre of mass's margin inside the support polygon with
   scipy's ``ConvexHull``, and the distance of every capsule pair with coal (the 49 pairs the
   constraint keeps apart, and all 120 of the humanoid's default pairs) — written to
   ``reports/whole_body/geometry.parquet`` beside the runner's ``results.parquet``;
3. ``reports/whole_body/README.md``: per back end and goal set, the plausible poses (hand and feet
   on target, centre of mass at least 2 cm inside the support polygon, no constrained pair closer
   than 0 — each to 1e-6 on the recomputed geometry), the solves judged successful, median time
   and iterations; the check that no success of the constrained sets penetrates or leaves the
   support; and images of typical poses without and with the constraints.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
RUN_DIR = ROOT / "runs" / os.environ.get("WHOLE_BODY_RUN", "whole_body")
REPORT_DIR = ROOT / "reports" / os.environ.get("WHOLE_BODY_RUN", "whole_body")
sys.path.insert(0, str(HERE))

import report as R  # noqa: E402
import targets as T  # noqa: E402

TOL = T.TOL
SESSIONS = "sessions.json"
REGIONS = tuple(T.REGIONS)
VARIANTS = T.VARIANTS


# ---- independent recomputation ---------------------------------------------------------------
def _coal_capsule(a, b, r):
    import coal
    from scipy.spatial.transform import Rotation

    L = float(np.linalg.norm(b - a))
    if L < 1e-12:
        return coal.Sphere(r), coal.Transform3s(np.eye(3), a)
    R, _ = Rotation.align_vectors([(b - a) / L], [[0, 0, 1]])
    return coal.Capsule(r, L), coal.Transform3s(R.as_matrix(), (a + b) / 2)


def _hull_margin(points: np.ndarray, c: np.ndarray) -> float:
    """How far c lies inside the convex hull of the 2D points (< 0 outside): scipy's hull."""
    from scipy.spatial import ConvexHull

    hull = ConvexHull(points)
    inside = -max(float(np.dot(eq[:2], c) + eq[2]) for eq in hull.equations)
    if inside >= 0:
        return inside
    v = points[hull.vertices]
    d = []
    for a, b in zip(v, np.roll(v, -1, axis=0), strict=True):
        t = np.clip(np.dot(c - a, b - a) / np.dot(b - a, b - a), 0, 1)
        d.append(np.linalg.norm(c - a - t * (b - a)))
    return -min(d)


def recompute(df: pd.DataFrame) -> pd.DataFrame:
    """The geometry of every returned pose, recomputed from its joints."""
    import coal

    from nlpik.collision.pairs import self_pairs
    from nlpik.figure import humanoid
    from nlpik.kinematics.fk import kinematics

    fig = humanoid(floating_base=True)
    kin = kinematics(fig)
    shape = {s.name: s for s in fig.shapes}
    all_pairs = [(fig.shapes[i].name, fig.shapes[j].name) for i, j in self_pairs(fig)]
    targets = {
        (v, r): [
            g["target"] for t in T.read_targets(f"{v}-{r}") for g in t if g["kind"] == "position"
        ]
        for v in VARIANTS
        for r in REGIONS
    }
    feet = {g.site: g for g in T.feet()}
    req = coal.DistanceRequest()
    req.gjk_tolerance = 1e-14
    rows = []
    for row in df.itertuples():
        q = np.asarray([] if row.q is None else row.q, dtype=float)
        if row.status == "refused" or q.size != fig.dof or not np.all(np.isfinite(q)):
            rows.append({"case_id": row.case_id})  # nothing returned to measure
            continue
        P, R = kin.links(q)
        caps = {}
        for n, s in shape.items():
            i = fig.joint_index[s.parent]
            caps[n] = (P[i] + R[i] @ s.a, P[i] + R[i] @ s.b, s.radius)

        def dist(a, b, caps=caps):
            s1, t1 = _coal_capsule(*caps[a])
            s2, t2 = _coal_capsule(*caps[b])
            return coal.distance(s1, t1, s2, t2, req, coal.DistanceResult())

        reach = [dist(a, b) for a, b in T.REACH_PAIRS]
        every = [dist(a, b) for a, b in all_pairs]
        variant, region = _split(row.goal_set)
        hand = kin.pose(q, "right_hand")[:3, 3]
        target = np.asarray(targets[(variant, region)][row.target])
        foot_pos, foot_rot = 0.0, 0.0
        for site, goal in feet.items():
            Tq = kin.pose(q, site)
            foot_pos = max(foot_pos, float(np.linalg.norm(Tq[:3, 3] - goal.target)))
            Rg = np.column_stack([goal.x_axis, goal.y_axis, np.cross(goal.x_axis, goal.y_axis)])
            c = np.clip((np.trace(Rg.T @ Tq[:3, :3]) - 1) / 2, -1, 1)
            foot_rot = max(foot_rot, float(np.arccos(c)))
        contacts = np.array([kin.pose(q, s)[:2, 3] for s in T.CONTACTS])
        margin = _hull_margin(contacts, kin.com(q)[:2])
        rows.append(
            {
                "case_id": row.case_id,
                "hand_error": float(np.linalg.norm(hand - target)),
                "feet_position_error": foot_pos,
                "feet_orientation_error": foot_rot,
                "com_margin": margin,
                "min_distance_reach_pairs": float(min(reach)),
                "min_distance_all_pairs": float(min(every)),
            }
        )
    return pd.DataFrame(rows)


def _split(goal_set: str) -> tuple[str, str]:
    variant, region = goal_set.rsplit("-", 1)
    return variant, region


def judged(df: pd.DataFrame, geo: pd.DataFrame) -> pd.DataFrame:
    """Results with the recomputed geometry and the plausibility verdict."""
    out = df.merge(geo, on="case_id", how="left")
    vr = out.goal_set.map(_split)
    out["variant"] = [v for v, _ in vr]
    out["region"] = [r for _, r in vr]
    out["refused"] = out.status == "refused"
    out["goals_met"] = (
        (out.hand_error <= 1e-3)
        & (out.feet_position_error <= 1e-3)
        & (out.feet_orientation_error <= 1e-2)
    )
    out["balanced"] = out.com_margin >= T.MARGIN - TOL
    out["clear"] = out.min_distance_reach_pairs >= -TOL
    out["plausible"] = out.goals_met & out.balanced & out.clear
    return out


def _trial_files() -> list[str]:
    """The config overrides that point its goal sets at a trial's target files (none for the
    study itself)."""
    import tomllib

    if T.DIR == HERE / "targets":
        return []
    sets = tomllib.loads((HERE / "config.toml").read_text())["goal_sets"]
    return [f'goal_sets.{i}.file="{T.DIR / g["name"]}.toml"' for i, g in enumerate(sets)]


@contextlib.contextmanager
def _session(resume: bool):
    """Record this part of the run — when it started and ended, the load average at each — in
    ``sessions.json`` beside the run (a run in parts has one entry per part; an interrupted part
    records its end too)."""
    path = RUN_DIR / SESSIONS
    old = json.loads(path.read_text()) if resume and path.exists() else []
    entry = {"started": _now(), "load_start": [round(x, 2) for x in os.getloadavg()]}
    RUN_DIR.mkdir(parents=True, exist_ok=True)
    try:
        yield
    finally:
        entry |= {"ended": _now(), "load_end": [round(x, 2) for x in os.getloadavg()]}
        path.write_text(json.dumps([*old, entry], indent=1) + "\n")


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="whole-body study")
    ap.add_argument("--report-only", action="store_true", help="rewrite the report from its data")
    ap.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted run in runs/whole_body (a long run in parts)",
    )
    args = ap.parse_args(argv)
    from nlpik.experiments import load_config, run_experiment
    from nlpik.reports import load_run
    from nlpik.reports.provenance import history_subset, write_data

    REPORT_DIR.mkdir(parents=True, exist_ok=True)
    if not args.report_only:
        T.main()
        t0 = time.perf_counter()
        config = load_config(HERE / "config.toml", _trial_files())
        with _session(args.resume):
            run_experiment(config, RUN_DIR, resume=args.resume, progress=sys.stderr.isatty())
        print(f"ran {RUN_DIR} in {time.perf_counter() - t0:.0f} s")
        run = load_run(RUN_DIR)
        write_data(REPORT_DIR, run.results, history_subset(run.history)[0], run.meta)
        (REPORT_DIR / SESSIONS).write_text((RUN_DIR / SESSIONS).read_text())
    df = pd.read_parquet(REPORT_DIR / "results.parquet")
    if not args.report_only or not (REPORT_DIR / "geometry.parquet").exists():
        recompute(df).to_parquet(REPORT_DIR / "geometry.parquet", index=False)
    meta = json.loads((REPORT_DIR / "run.json").read_text())
    sessions = REPORT_DIR / SESSIONS
    meta["sessions"] = json.loads(sessions.read_text()) if sessions.exists() else []
    d = judged(df, pd.read_parquet(REPORT_DIR / "geometry.parquet"))
    pictures = R.images(d, REPORT_DIR)
    R.write_readme(d, meta, REPORT_DIR, pictures)
    print(f"wrote {REPORT_DIR / 'README.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
