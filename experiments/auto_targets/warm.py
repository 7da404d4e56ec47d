"""The in-process measurements of ``run.py``: solves with the compiled library loaded, the VM
route beside it, unreachable goals, the near-tolerance case and tolerances asked for.
"""

from __future__ import annotations

import time

import numpy as np

from nlpik.compiled import background
from nlpik.figure.builtin import builtin_figure, chain, panda
from nlpik.goals import OrientationGoal, PoseGoal, random_reachable_goals, unreachable_goals
from nlpik.kinematics.fk import kinematics
from nlpik.problem.builder import build_problem
from nlpik.solvers import solve

QUIET = {"history": False}
#: The race's models (experiments/peers/models.py): figure, frames, tolerances, budget [s], seed.
RACE = {
    "panda": ("panda", ("panda_hand_tcp",), 1e-4, 1e-3, 0.005, 20001),
    "panda-1e-5": ("panda", ("panda_hand_tcp",), 1e-5, 1e-5, 0.005, 20001),
    "humanoid": ("humanoid", ("left_hand", "right_hand", "left_foot", "right_foot", "head_top"),
                 1e-4, 1e-3, 0.020, 20002),
    "chain-100": ("chain-100", ("tip",), 1e-4, 1e-3, 0.020, 20003),
}  # fmt: skip
#: The unreachable study's goal sets (experiments/unreachable/config.toml), by figure.
UNREACHABLE = [
    ("chain-7", "tip-beyond", ["position:tip"], "beyond", 5000),
    ("chain-30", "tip-beyond", ["position:tip"], "beyond", 5000),
    ("chain-7", "tip-conflict", ["position:tip"], "conflict", 6000),
    ("chain-30", "tip-conflict", ["position:tip"], "conflict", 6000),
    ("humanoid", "hands-head-beyond",
     ["position:left_hand", "position:right_hand", "position:head_top"], "beyond", 7000),
    ("humanoid", "hands-conflict", ["position:left_hand", "position:right_hand"], "conflict", 8000),
]  # fmt: skip
#: The back ends whose least objective auto's is compared with (the study's settings).
PEERS = {
    "ipopt": {"max_iter": 500},
    "sqpmethod": {"max_iter": 500},
    "zhao-badler": {"max_iter": 500},
    "nlopt-slsqp": {"max_iter": 500},
    "restarts": {"max_iter": 500},
}


def mid(fig) -> np.ndarray:
    lo, hi = fig.lower, fig.upper
    return np.where(np.isfinite(lo) & np.isfinite(hi), (lo + hi) / 2, 0.0)


def idle(limit: float = 600.0) -> None:
    """Wait until no background build of this process runs (a builder beside a timed pass
    takes a core from it)."""
    end = time.perf_counter() + limit
    while any(j.running() for j in background.jobs()) and time.perf_counter() < end:
        time.sleep(0.2)


def race(name: str, n: int, settings: dict | None = None, budget: float | None = None) -> list:
    """The held-out race for one model: ``n`` targets in a row (the block pass), one row each
    (``budget``: another time limit than the race's)."""
    fig_name, frames, tp, tr, race_budget, seed = RACE[name]
    budget = race_budget if budget is None else budget
    fig = builtin_figure(fig_name)
    kin = kinematics(fig)
    rng = np.random.default_rng(seed)
    targets = [[kin.pose(q, f) for f in frames] for q in [fig.random_q(rng) for _ in range(n)]]
    goals0 = [PoseGoal.from_matrix(f, T) for f, T in zip(frames, targets[0], strict=True)]
    pr = build_problem(fig, goals0, tolerances={"position": tp, "orientation": tr})
    st = {**QUIET, **(settings or {})}
    solve(pr, "auto", st)  # prepared (and its library loaded) before the timed pass
    idle()
    q0, rows = mid(fig), []
    for i, T in enumerate(targets):
        p = pr.pack([PoseGoal.from_matrix(f, X) for f, X in zip(frames, T, strict=True)])
        t = time.perf_counter()
        r = solve(pr, "auto", {**st, "time_limit": budget}, q0=q0, p=p)
        wall = time.perf_counter() - t
        rows.append(
            {"model": name, "target": i, "wall": wall, "solve_time": r.solve_time,
             "success": r.success, "status": r.status.value, "iterations": r.iterations,
             "compiled": "compiled" in r.message}
        )  # fmt: skip
    return rows


def unreachable() -> tuple[list[dict], list[dict]]:
    """(unreachable rows: every back end on every target and start; reachable rows: auto on
    reachable targets of the same figures and goal structures)."""
    rows, reach = [], []
    for fig_name, gset, template, mode, seed in UNREACHABLE:
        fig = builtin_figure(fig_name)
        problems = []
        for i in range(4):
            goals = unreachable_goals(fig, template, rng=seed + i, mode=mode)
            problems.append(build_problem(fig, goals))
        # the compiled library built first (foreground), so that every solve timed is compiled
        solve(problems[0], "auto", {**QUIET, "fast_settings": {"compile": "wait"}})
        idle()
        for i, pr in enumerate(problems):
            for start in ("rest", "random"):
                q0 = fig.rest if start == "rest" else fig.random_q(np.random.default_rng(i))
                for solver, st in {"auto": {}, **PEERS}.items():
                    r = solve(pr, solver, {**QUIET, "time_limit": 2.0, **st}, q0=q0)
                    rows.append(
                        {"figure": fig_name, "goal_set": gset, "target": i, "start": start,
                         "solver": solver, "objective": r.objective, "solve_time": r.solve_time,
                         "status": r.status.value, "raw_status": r.raw_status}
                    )  # fmt: skip
        pr = problems[0]
        # the same structure, reachable (a conflict pairs each template goal with a second one)
        full = [g for g in template for _ in range(2 if mode == "conflict" else 1)]
        for i in range(30):
            goals, _ = random_reachable_goals(fig, full, 900 + i)
            p = pr.pack(goals)
            for start in ("rest", "random"):
                q0 = fig.rest if start == "rest" else fig.random_q(np.random.default_rng(i))
                r = solve(pr, "auto", QUIET, q0=q0, p=p)
                reach.append(
                    {"figure": fig_name, "goal_set": gset, "target": i, "start": start,
                     "solve_time": r.solve_time, "success": r.success}
                )  # fmt: skip
    return rows, reach


def near_tolerance(n: int = 100) -> list[dict]:
    """The issue's case: an orientation met within 0.008 rad at the start (tolerance 0.01), a
    3-link chain turned about the goal's z axis."""
    fig = chain(3, axes="z")
    kin = kinematics(fig)
    R = kin.pose(np.array([0.0, 0.0, 0.008]), "tip")[:3, :3]
    pr = build_problem(
        fig,
        [OrientationGoal("tip", tuple(R[:, 0]), tuple(R[:, 1]))],
        tolerances={"orientation": 0.01},
    )
    solve(pr, "auto", QUIET)
    rows = []
    for _ in range(n):
        t = time.perf_counter()
        r = solve(pr, "auto", QUIET, q0=np.zeros(3))
        rows.append(
            {"wall": time.perf_counter() - t, "solve_time": r.solve_time, "success": r.success,
             "attempts": int(r.message.split(" attempts")[0].rsplit(" ", 1)[-1]),
             "raw_status": r.raw_status}
        )  # fmt: skip
    return rows


TIGHT_SOLVERS = [
    "auto", "fastpath", "dls", "dls-fixed", "zhao-badler", "restarts", "jacobian-transpose",
    "ipopt", "ipopt-lbfgs", "sqpmethod", "sqp-gauss-newton", "sqp-lbfgs", "sqp-trust-region",
    "fatrop", "nlopt-slsqp", "nlopt-lbfgs", "nlopt-tnewton", "nlopt-var2", "nlopt-auglag",
    "nlopt-mma", "nlopt-ccsaq",
]  # fmt: skip


def tolerance(tol: float = 1e-9, n: int = 4) -> list[dict]:
    """Every back end that takes a pose goal, asked for ``tol`` m and rad on Panda poses from
    starts near them: the errors it returns (recomputed by the judge)."""
    fig = panda()
    kin = kinematics(fig)
    rng = np.random.default_rng(4)
    cases = []
    for _ in range(n):
        q = fig.random_q(rng)
        q0 = np.clip(q + rng.normal(scale=0.1, size=fig.dof), fig.lower, fig.upper)
        cases.append((kin.pose(q, "panda_hand_tcp"), q0))
    rows = []
    for solver in TIGHT_SOLVERS:
        for i, (T, q0) in enumerate(cases):
            pr = build_problem(
                fig, [PoseGoal.from_matrix("panda_hand_tcp", T)],
                tolerances={"position": tol, "orientation": tol},
            )  # fmt: skip
            r = solve(pr, solver, {**QUIET, "time_limit": 5.0}, q0=q0)
            e = r.goal_errors[0] if r.goal_errors else {}
            rows.append(
                {"solver": solver, "target": i, "tolerance": tol, "success": r.success,
                 "position": e.get("position", np.nan), "orientation": e.get("orientation", np.nan),
                 "raw_status": r.raw_status}
            )  # fmt: skip
    return rows
