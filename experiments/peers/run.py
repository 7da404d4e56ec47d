"""The race: nlpik and the peer IK libraries side by side in one run.

Same models, targets, start, caps and success test for every library.

    pip install -e '.[peers]'                 # ikpy, pinocchio, pink, mink (+ mujoco, daqp), drake
    python experiments/peers/run.py           # all models, 200 targets each (chain-1000: 50)
    python experiments/peers/run.py --quick   # 20 targets per model, a smoke run
    python experiments/peers/run.py --report-only   # redraw reports/peers from results.csv

Two protocols per model (see ``models.py`` for models, targets, start and the success test):

- ``one-start``: one solve from the fixed start, each library with its own iteration cap and a
  wall-clock cap per target (``Model.cap``) where its loop can stop;
- ``restarts``: the model's budget per target (Panda 5 ms, humanoid and chain-100 20 ms,
  chain-1000 50 ms); nlpik's ``auto`` restarts inside its solve, every other library is restarted
  by the same loop here (first from the start, then from seeded random joints within the limits)
  with the success test after each attempt, until success or the budget is spent.

Times are wall clock around the library's call (for restarts around all attempts and checks),
failures included; nlpik's include ``solve()``'s judge on recomputed FK.  Rows go to
``reports/peers/results.csv``; ``report.py`` writes the README and the plot.
"""

from __future__ import annotations

import argparse
import logging
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from models import models  # noqa: E402
from report import write_report  # noqa: E402
from runners import runners  # noqa: E402

ROOT = HERE.parents[1]
OUT = ROOT / "reports" / "peers"
#: Runners that are not run on a model of more DoF (their solve cannot be interrupted and takes
#: seconds to minutes there: IPOPT's exact-Hessian setup, SNOPT's dense problem, ikpy's scipy).
MAX_DOF = {
    "drake": 100,
    "casadi-ipopt": 100,
    "nlpik-ipopt": 100,
    "pinocchio-clik": 100,  # pinocchio's Data holds nv³ tensors: killed at > 8 GB on chain-1000
    "pink": 100,
}
ONE_START = (
    "nlpik-fastpath-1start",
    "nlpik-ipopt",
    "casadi-ipopt",
    "pinocchio-clik",
    "pink",
    "mink",
    "ikpy",
    "drake",
)
RESTARTS = (
    "nlpik-auto",
    "nlpik-ipopt",
    "casadi-ipopt",
    "pinocchio-clik",
    "pink",
    "mink",
    "ikpy",
    "drake",
)


def one_target(model, runner, protocol: str, k: int) -> dict:
    """Solve target ``k`` of ``model`` with ``runner`` under ``protocol``: one result row."""
    targets = model.targets[k]
    model.goal_T = targets
    rng = np.random.default_rng(1000 + k)
    budget = model.budget if protocol == "restarts" else model.cap
    runner.load(targets)
    t0 = time.perf_counter()
    deadline = t0 + budget
    attempts, iters = 0, 0
    if runner.name == "nlpik-auto":
        runner.settings = {"time_limit": budget}
    q0 = model.start
    ok = False
    error = ""
    while True:
        try:
            q, it = runner.solve(targets, q0, deadline)
        except Exception as exc:  # noqa: BLE001 - a library that raises fails this attempt
            error = f"{type(exc).__name__}: {exc}"[:200]
            q, it = np.full(model.figure.dof, np.nan), 0
        t_end = time.perf_counter()  # the time stops with the library's answer
        attempts += 1
        iters += int(it)
        # the shared test after an attempt decides a restart: counted from the second attempt on
        ok = model.check(q, targets)
        stop = ok or protocol == "one-start" or runner.name == "nlpik-auto"
        if stop or time.perf_counter() > deadline:
            break
        q0 = model.figure.random_q(rng)
    elapsed = t_end - t0
    pe, re, viol = model.errors(q, targets)
    row = {
        "model": model.name,
        "protocol": protocol,
        "runner": runner.name,
        "target": k,
        "success": bool(ok),
        "time": elapsed,
        "iterations": iters,
        "attempts": attempts,
        "position_error": pe,
        "rotation_error": re,
        "limit_violation": viol,
        "dof": model.figure.dof,
        "goals": len(model.frames),
        "error": error,
    }
    last = getattr(runner, "last", None)
    if last is not None:
        row["backend_time"] = last.solve_time
        row["raw_status"] = last.raw_status
    if hasattr(runner, "solve_only"):
        row["backend_time"] = runner.solve_only
    return row


def machine() -> dict:
    """Commit, CPU, load and library versions of this run."""

    def out(cmd):
        try:
            return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT).stdout.strip()
        except OSError:
            return ""

    import casadi

    cpu = next(
        (
            ln.split(":", 1)[1].strip()
            for ln in Path("/proc/cpuinfo").read_text().splitlines()
            if ln.startswith("model name")
        ),
        platform.processor(),
    )
    versions = {
        "casadi": casadi.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }
    for _mod, dist in (
        ("pinocchio", "pin"),
        ("pink", "pin-pink"),
        ("mink", "mink"),
        ("mujoco", "mujoco"),
        ("ikpy", "ikpy"),
        ("pydrake", "drake"),
        ("daqp", "daqp"),
    ):
        try:
            from importlib.metadata import version

            versions[dist] = version(dist)
        except Exception:  # noqa: BLE001
            versions[dist] = "absent"
    return {
        "commit": out(["git", "rev-parse", "HEAD"]),
        "dirty": bool(out(["git", "status", "--porcelain", "-uno"])),
        "cpu": cpu,
        "nproc": os.cpu_count(),
        "load_before": os.getloadavg()[0],
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        **versions,
    }


def main(argv=None) -> int:
    """Run the race (or redraw its report) and write reports/peers."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="20 targets per model")
    ap.add_argument(
        "--report-only", action="store_true", help="redraw from reports/peers/results.csv"
    )
    ap.add_argument("--models", nargs="*", help="only these models")
    ap.add_argument("--runners", nargs="*", help="only these runners")
    args = ap.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    if args.report_only:
        write_report(OUT)
        return 0
    logging.getLogger().setLevel(logging.ERROR)  # pink logs every clipped configuration
    info = machine()
    rows = []
    t_run = time.perf_counter()
    for model in models(args.quick, args.models):
        chosen = []
        for runner in runners():
            if args.runners and runner.name not in args.runners:
                continue
            if not runner.takes(model) or model.figure.dof > MAX_DOF.get(runner.name, 10**9):
                continue
            t = time.perf_counter()
            runner.setup(model)
            chosen.append((runner, time.perf_counter() - t))
        for protocol, members in (("one-start", ONE_START), ("restarts", RESTARTS)):
            group = [(r, s) for r, s in chosen if r.name in members]
            # interleaved: every library on target k before any on target k + 1, so that a change
            # of load on the shared machine hits all of them alike (and each call finds the
            # caches full of the other libraries' code and data)
            # The order alternates between targets (reversed on odd k), so that no library always
            # follows the same one: a call right after another library's call of the same code
            # (IPOPT through nlpik, then IPOPT directly) finds it warm in the caches.
            got: dict[tuple[str, str], list[dict]] = {}
            for k in range(len(model.targets)):
                for runner, setup in group if k % 2 == 0 else group[::-1]:
                    row = one_target(model, runner, protocol, k)
                    row["setup_time"], row["order"] = setup, "interleaved"
                    got.setdefault((runner.name, "interleaved"), []).append(row)
            # in a block: each library on all the targets in a row, as an application solving one
            # query after another calls it (and as TRAC-IK's published figures are timed)
            for runner, setup in group:
                for k in range(len(model.targets)):
                    row = one_target(model, runner, protocol, k)
                    row["setup_time"], row["order"] = setup, "block"
                    got.setdefault((runner.name, "block"), []).append(row)
            for (name, order), rs in got.items():
                rows += rs
                ok = sum(r["success"] for r in rs)
                med = np.median([r["time"] for r in rs]) * 1e3
                print(
                    f"{model.name:11s} {protocol:9s} {name:22s} {order:11s} {ok}/{len(rs)} median "
                    f"{med:.3f} ms",
                    flush=True,
                )
    info["load_after"] = os.getloadavg()[0]
    info["run_seconds"] = time.perf_counter() - t_run
    df = pd.DataFrame(rows)
    df.to_csv(OUT / "results.csv", index=False)
    pd.Series(info).to_json(OUT / "machine.json", indent=1)
    write_report(OUT)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
