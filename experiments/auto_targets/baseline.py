"""The held-out race against the code before issue 20, in the same run: does the speed regress?

The absolute targets (Panda ≤ 0.1 ms, ...) were met on a quiet machine; on two shared cores the
same code runs slower.  So the race runs here for this checkout and for ``BASELINE`` (the main
branch before the first change of issue 20), each in a fresh process, in turns (new, old, new,
old), on the same targets, start and budget as ``warm.race`` — and the ratio of their medians is
the measure of a regression that the load cannot fake.  The old source is taken with
``git archive`` into a temporary folder; both share one compiled cache of their own, filled
before the timed turns.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

from warm import RACE

#: The main branch before issue 20's first commit (200f2cb, the certificate hooks).
BASELINE = "8487feb"

#: One race in a fresh process: the source in PYTHONPATH decides which code runs.
SCRIPT = """
import json, sys, time
import numpy as np
from nlpik.figure.builtin import builtin_figure
from nlpik.goals import PoseGoal
from nlpik.kinematics.fk import kinematics
from nlpik.problem.builder import build_problem
from nlpik.solvers import solve
import nlpik
RACE, n, code = json.loads(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
where = str(nlpik.__file__)  # which source ran
for name, (fig_name, frames, tp, tr, budget, seed) in RACE.items():
    fig = builtin_figure(fig_name)
    kin = kinematics(fig)
    rng = np.random.default_rng(seed)
    targets = [[kin.pose(q, f) for f in frames] for q in [fig.random_q(rng) for _ in range(n)]]
    goals = [PoseGoal.from_matrix(f, T) for f, T in zip(frames, targets[0])]
    pr = build_problem(fig, goals, tolerances={"position": tp, "orientation": tr})
    st = {"history": False}
    if code == "new":  # its library built now, and no builder left beside the timed pass
        from nlpik.compiled import background
        solve(pr, "auto", {**st, "fast_settings": {"compile": "wait"}})
        while any(j.running() for j in background.jobs()):
            time.sleep(0.2)
    solve(pr, "auto", st)
    lo, hi = fig.lower, fig.upper
    q0 = np.where(np.isfinite(lo) & np.isfinite(hi), (lo + hi) / 2, 0.0)
    for i, T in enumerate(targets):
        p = pr.pack([PoseGoal.from_matrix(f, X) for f, X in zip(frames, T)])
        t = time.perf_counter()
        r = solve(pr, "auto", {**st, "time_limit": budget}, q0=q0, p=p)
        wall = time.perf_counter() - t
        print(json.dumps({"model": name, "code": code, "target": i, "wall": wall,
                          "solve_time": r.solve_time, "success": bool(r.success),
                          "compiled": "compiled" in r.message, "source": where}))
"""


def _old_source(root: Path, folder: Path) -> Path:
    """``BASELINE``'s src/ extracted into ``folder``."""
    tar = folder / "src.tar"
    with tar.open("wb") as fh:
        subprocess.run(["git", "archive", BASELINE, "src"], cwd=root, stdout=fh, check=True)
    with tarfile.open(tar) as tf:
        tf.extractall(folder, filter="data")
    return folder / "src"


def _race(src: Path, code: str, n: int, cache: Path) -> list[dict]:
    env = {**os.environ, "PYTHONPATH": str(src), "NLPIK_CACHE_DIR": str(cache)}
    env.pop("NLPIK_BUILD", None)
    races = {k: list(v) for k, v in RACE.items()}
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT, json.dumps(races), str(n), code],
        env=env, capture_output=True, text=True, cwd=src.parent,
    )  # fmt: skip
    if out.returncode != 0:
        raise RuntimeError(f"race ({code}): {out.stderr.strip().splitlines()[-1]}")
    return [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]


def turns(root: Path, n: int, pairs: int = 2) -> list[dict]:
    """The race of this checkout ('new') and of ``BASELINE`` ('old'), ``pairs`` turns each."""
    folder = Path(tempfile.mkdtemp(prefix="nlpik-baseline-"))
    # NLPIK_BASELINE_CACHE: a cache folder an earlier run filled (the old code's libraries take
    # minutes to build; the turns are timed after the fill either way)
    cache = Path(os.environ.get("NLPIK_BASELINE_CACHE") or folder / "cache")
    new, old = root / "src", _old_source(root, folder)
    for code, src in (("new", new), ("old", old)):  # fill the cache first (not timed)
        _race(src, code, 1, cache)
    rows = []
    for turn in range(pairs):
        for code, src in (("new", new), ("old", old)):
            rows += [{**r, "turn": turn} for r in _race(src, code, n, cache)]
    return rows
