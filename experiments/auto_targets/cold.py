"""The cold-start measurements of ``run.py``: fresh processes with an empty compiled cache.

Each measurement runs a small script in a new Python process (``NLPIK_CACHE_DIR`` a new empty
folder), which prints one JSON line: its import time and the wall time of what it measures.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROBOTS = "cmeel.prefix/share/example-robot-data/robots"
HUMANOID = ("left_hand", "right_hand", "left_foot", "right_foot", "head_top")

#: A script's common head: the imports (timed) and the humanoid's middle-of-range start.
HEAD = """
import json, time
t0 = time.perf_counter()
import numpy as np
from nlpik.figure.builtin import builtin_figure
from nlpik.goals import AimGoal, PoseGoal, PositionGoal
from nlpik.kinematics.fk import kinematics
from nlpik.problem.builder import build_problem
from nlpik.solvers import solve
t_imports = time.perf_counter() - t0
TOL = {"position": 1e-4, "orientation": 1e-3}
def mid(fig):
    lo, hi = fig.lower, fig.upper
    return np.where(np.isfinite(lo) & np.isfinite(hi), (lo + hi) / 2, 0.0)
"""

SCRIPTS = {
    # five pose goals on the humanoid, then a second structure on the same figure
    "humanoid": """
t = time.perf_counter()
fig = builtin_figure("humanoid"); kin = kinematics(fig)
q = fig.random_q(np.random.default_rng(SEED))
pr = build_problem(fig, [PoseGoal.from_matrix(f, kin.pose(q, f)) for f in FRAMES], tolerances=TOL)
r = solve(pr, "auto", {"history": False}, q0=mid(fig))
first = time.perf_counter() - t
t = time.perf_counter()
q = fig.random_q(np.random.default_rng(SEED + 1))
T = {s: kin.pose(q, s) for s in ("left_hand", "right_hand", "eyes")}
goals = [PositionGoal("left_hand", tuple(T["left_hand"][:3, 3])),
         PoseGoal.from_matrix("right_hand", T["right_hand"]),
         AimGoal("eyes", tuple(T["eyes"][:3, 3] + 1.5 * T["eyes"][:3, 0]))]
pr2 = build_problem(fig, goals, tolerances=TOL)
r2 = solve(pr2, "auto", {"history": False}, q0=mid(fig))
second = time.perf_counter() - t
print(json.dumps({"imports": t_imports, "first": first, "first_ok": r.success,
                  "first_msg": r.message, "second": second, "second_ok": r2.success}))
""",
    "chain-1000": """
t = time.perf_counter()
fig = builtin_figure("chain-1000"); kin = kinematics(fig)
q = fig.random_q(np.random.default_rng(SEED))
pr = build_problem(fig, [PoseGoal.from_matrix("tip", kin.pose(q, "tip"))], tolerances=TOL)
r = solve(pr, "auto", {"history": False}, q0=mid(fig))
first = time.perf_counter() - t
print(json.dumps({"imports": t_imports, "first": first, "first_ok": r.success,
                  "first_msg": r.message}))
""",
    "talos": """
import glob, site
from nlpik.figure.urdf import load_urdf
t = time.perf_counter()
talos = "/ROBOTS/talos_data/robots/talos_reduced.urdf"
urdf = [p for d in site.getsitepackages() for p in glob.glob(d + talos)][0]
fig = load_urdf(urdf, all_links=True); kin = kinematics(fig)  # the hands are inner links
q = fig.random_q(np.random.default_rng(SEED))
hands = ("gripper_left_base_link", "gripper_right_base_link")
pr = build_problem(fig, [PoseGoal.from_matrix(h, kin.pose(q, h)) for h in hands], tolerances=TOL)
r = solve(pr, "auto", {"history": False}, q0=mid(fig))
first = time.perf_counter() - t
print(json.dumps({"imports": t_imports, "first": first, "first_ok": r.success,
                  "first_msg": r.message, "dof": fig.dof}))
""",
    # background build on: solves in the VM until the library switches in, then compiled
    "switch": """
fig = builtin_figure("humanoid"); kin = kinematics(fig)
rng = np.random.default_rng(SEED)
def goals():
    q = fig.random_q(rng)
    return [PoseGoal.from_matrix(f, kin.pose(q, f)) for f in FRAMES]
pr = build_problem(fig, goals(), tolerances=TOL)
from nlpik.compiled import background
t0 = time.perf_counter(); rows = []; switched = None; done_at = None
while time.perf_counter() - t0 < 400 and (done_at is None or len(rows) < done_at + 200):
    p = pr.pack(goals())
    idle = not any(j.running() for j in background.jobs())  # the judge's FK builds last
    t = time.perf_counter()
    r = solve(pr, "auto", {"history": False, "time_limit": 0.02}, q0=mid(fig), p=p)
    rows.append((t - t0, time.perf_counter() - t, r.success, "compiled" in r.message, idle))
    if switched is None and rows[-1][3]:
        switched = t - t0
    if done_at is None and rows[-1][3] and idle:
        done_at = len(rows) - 1
print(json.dumps({"imports": t_imports, "switched": switched, "rows": rows}))
""",
}


def run_script(kind: str, seed: int, cache: Path | None = None, build: str = "") -> dict:
    """Run one cold script in a fresh process (a new empty cache unless ``cache``)."""
    body = SCRIPTS[kind].replace("FRAMES", repr(HUMANOID)).replace("SEED", str(seed))
    code = textwrap.dedent(HEAD) + textwrap.dedent(body).replace("ROBOTS", ROBOTS)
    folder = cache or Path(tempfile.mkdtemp(prefix="nlpik-cold-"))
    env = {**os.environ, "NLPIK_CACHE_DIR": str(folder)}
    if build:
        env["NLPIK_BUILD"] = build
    t = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if out.returncode != 0:
        raise RuntimeError(f"{kind}: {out.stderr.strip().splitlines()[-1]}")
    return {"kind": kind, "seed": seed, "process_wall": wall, **json.loads(out.stdout)}


def cli_command(goals: list[str]) -> list[str]:
    """The ``nlpik solve humanoid`` command with these goals."""
    exe = Path(sys.executable).with_name("nlpik")
    return [str(exe), "solve", "humanoid", *[a for g in goals for a in ("--goal", g)], "--json"]


def time_cli(goals: list[str], cache: Path) -> tuple[float, bool]:
    """(wall [s], success) of one whole ``nlpik solve`` command on the cache folder ``cache``."""
    env = {**os.environ, "NLPIK_CACHE_DIR": str(cache)}
    t = time.perf_counter()
    out = subprocess.run(cli_command(goals), env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t
    doc = json.loads(out.stdout)
    return wall, bool(doc["success"])


PREBUILD = """
import sys
from nlpik.compiled import cache
from nlpik.compiled.build import compile_functions
from nlpik.figure.builtin import builtin_figure
from nlpik.goals import parse_goal
from nlpik.problem.builder import build_problem
from nlpik.solvers import solve
fig = builtin_figure("humanoid")
goals = [parse_goal(g)[0] for g in sys.argv[1:]]
pr = build_problem(fig, goals)
r = solve(pr, "auto", {"history": False, "fast_settings": {"compile": "wait"}})
assert "compiled" in r.message, r.message
fn = pr.kinematics.sites_fn
compile_functions("fk", cache.artefact_key(fn.serialize()), [fn])
"""


def prebuild_cli(goals: list[str], cache: Path) -> None:
    """Fill ``cache`` with the libraries the CLI command loads (the loop and the judge's FK)."""
    env = {**os.environ, "NLPIK_CACHE_DIR": str(cache), "NLPIK_BUILD": "off"}
    out = subprocess.run(
        [sys.executable, "-c", PREBUILD, *goals], env=env, capture_output=True, text=True
    )
    if out.returncode != 0:
        raise RuntimeError(out.stderr.strip().splitlines()[-1])
