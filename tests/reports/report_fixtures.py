"""A synthetic run directory in the results schema (docs/results-schema.md), for report tests.

Times follow t = c_s · dof^k_s times log-normal noise, so scaling and timing statistics have
known answers; each solver fails a known fraction of cases with a known mix of statuses.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

#: solver_label -> (solver, c [s], k, success probability, failure statuses)
SOLVERS = {
    "ipopt": ("ipopt", 2e-4, 1.5, 0.9, ("local_minimum", "max_iter")),
    "dls[damping=0.1]": ("dls", 5e-5, 1.0, 0.6, ("max_iter", "time_limit")),
    "zhao-badler": ("zhao-badler", 1e-4, 2.0, 0.75, ("local_minimum", "error")),
}
TIME_LIMIT = 0.5


def synthetic_results(
    dofs=(7, 14, 28), n_targets: int = 12, solvers=SOLVERS, seed: int = 0, noise: float = 0.3
) -> pd.DataFrame:
    """One row per (figure, target, solver) with every results-schema column."""
    rng = np.random.default_rng(seed)
    rows = []
    for dof in dofs:
        figure = f"chain-{dof}"
        for target in range(n_targets):
            for label, (solver, c, k, p_ok, fails) in solvers.items():
                ok = bool(rng.random() < p_ok)
                status = "success" if ok else fails[int(rng.integers(len(fails)))]
                t = c * dof**k * float(np.exp(noise * rng.standard_normal()))
                if status == "time_limit":
                    t = TIME_LIMIT * 1.01
                iters = int(rng.integers(5, 40))
                err_p = 10 ** rng.uniform(-6, -4) if ok else 10 ** rng.uniform(-2, -1)
                err_o = 10 ** rng.uniform(-5, -3) if ok else 10 ** rng.uniform(-1.5, -0.5)
                settings = {"max_iter": 200, "time_limit": TIME_LIMIT, "tol": 1e-10}
                if solver == "dls":
                    settings["damping"] = 0.1
                rows.append(
                    {
                        "case_id": f"{figure}/reach/t{target}/rest/{label}/r0",
                        "figure": figure,
                        "dof": dof,
                        "goal_set": "reach",
                        "n_goals": 2,
                        "target": target,
                        "target_seed": 1000 + target,
                        "start": "rest",
                        "start_seed": -1,
                        "solver": solver,
                        "solver_label": label,
                        "settings": json.dumps(settings),
                        "repetition": 0,
                        "status": status,
                        "success": ok,
                        "raw_status": "Solve_Succeeded" if ok else status.upper(),
                        "message": "" if status != "error" else "RuntimeError: boom",
                        "iterations": iters,
                        "n_f": iters + 1,
                        "n_grad": iters,
                        "setup_time": 0.01 if target == 0 else 0.0,
                        "build_time": 0.05,
                        "solve_time": t,
                        "objective": err_p**2,
                        "err_position": err_p,
                        "err_orientation": err_o,
                        "err_aim": np.nan,
                        "err_distance": np.nan,
                        "viol_bounds": 0.0,
                        "viol_linear": 0.0,
                        "viol_hard": 0.0,
                        "joint_jump": float(rng.uniform(0, 1)),
                        "q": list(rng.uniform(-1, 1, dof)),
                        "worker": "serial",
                    }
                )
    return pd.DataFrame(rows)


def synthetic_history(results: pd.DataFrame) -> pd.DataFrame:
    """Geometric decrease of objective and errors from 1 to each case's final values."""
    rows = []
    for r in results.itertuples(index=False):
        n = r.iterations
        for i in range(n + 1):
            s = i / n
            # exact zeros happen
            final_obj = 0.0 if r.success and r.target % 3 == 0 else r.objective
            rows.append(
                {
                    "case_id": r.case_id,
                    "figure": r.figure,
                    "goal_set": r.goal_set,
                    "solver": r.solver,
                    "solver_label": r.solver_label,
                    "target": r.target,
                    "repetition": r.repetition,
                    "iteration": i,
                    "elapsed": r.solve_time * s,
                    "objective": final_obj
                    if i == n
                    else max(final_obj, 1.0) ** (1 - s) * max(r.objective, 1e-20) ** s,
                    "violation": 0.0,
                    "err_position": r.err_position**s,
                    "err_orientation": r.err_orientation**s,
                    "err_aim": np.nan,
                    "err_distance": np.nan,
                }
            )
    return pd.DataFrame(rows)


def run_meta(name: str, n_cases: int, finished: bool = True) -> dict:
    return {
        "name": name,
        "config_path": "configs/synthetic.toml",
        "config_given": "[run]\nname = 'synthetic'\n",
        "config_resolved": {
            "experiment": {
                "name": name,
                "description": "",
                "repetitions": 1,
                "time_limit": TIME_LIMIT,
                "tolerances": {"position": 2e-3},
                "executor": "serial",
                "workers": 1,
                "history": True,
            },
            "goal_sets": [
                {
                    "name": "reach",
                    "figures": ["chain-7"],
                    "generator": "reachable",
                    "targets": 12,
                    "seed": 1000,
                    "tolerances": {"orientation": 0.05},
                    "hard_tolerance": 1e-6,
                }
            ],
            "solvers": [
                {"name": "ipopt", "label": "ipopt", "settings": {}, "swept": {}},
                {
                    "name": "dls",
                    "label": "dls[damping=0.1]",
                    "settings": {"damping": 0.1},
                    "swept": {"damping": 0.1},
                },
            ],
        },
        "overrides": [],
        "executor": "serial",
        "workers": 1,
        "versions": {
            "nlpik": "0.1.0",
            "casadi": "3.8.2",
            "nlopt": "2.11",
            "numpy": "2.3.0",
            "python": "3.11.2",
        },
        "machine": {
            "cpu": "Synthetic CPU @ 3 GHz",
            "nproc": 2,
            "platform": "Linux-x86_64",
            "memory_gb": 8.0,
        },
        "git_commit": "0123456789abcdef",
        "started": "2026-12-13T10:00:00",
        "finished": "2026-12-13T10:05:00" if finished else None,
        "n_cases": n_cases,
        "n_done": n_cases if finished else n_cases // 2,
    }


def write_run_dir(
    path: Path,
    *,
    dofs=(7, 14, 28),
    n_targets: int = 12,
    history: bool = True,
    complete: bool = True,
    name: str = "synthetic",
    seed: int = 0,
) -> Path:
    """Write a run directory: run.json, cases.json, parts/, and (if complete) the whole tables."""
    path = Path(path)
    (path / "parts").mkdir(parents=True, exist_ok=True)
    res = synthetic_results(dofs, n_targets, seed=seed)
    hist = synthetic_history(res) if history else None
    (path / "cases.json").write_text(json.dumps([{"case_id": c} for c in res["case_id"]]))
    (path / "run.json").write_text(json.dumps(run_meta(name, len(res), complete), indent=1))
    half = len(res) // 2
    chunks = [res.iloc[:half], res.iloc[half:]] if complete else [res.iloc[:half]]
    for k, chunk in enumerate(chunks):
        chunk.to_parquet(path / "parts" / f"results-{k}.parquet", index=False)
        if hist is not None:
            hist[hist.case_id.isin(chunk.case_id)].to_parquet(
                path / "parts" / f"history-{k}.parquet", index=False
            )
    if complete:
        res.sort_values("case_id").to_parquet(path / "results.parquet", index=False)
        if hist is not None:
            hist.sort_values(["case_id", "iteration"]).to_parquet(
                path / "history.parquet", index=False
            )
    return path
