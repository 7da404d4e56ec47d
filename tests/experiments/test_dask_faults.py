"""Faults on the Dask executor, on a loopback cluster of two worker processes with nannies.

A back end that hangs is timed out and its worker restarted, one that kills its worker process is
marked ``error``, and the run goes on; a run interrupted among such faults and resumed holds
every case exactly once.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import pandas as pd
import pytest
from experiment_helpers import chain3_config, run_and_kill

from nlpik.cli import main
from nlpik.experiments.config import load_config
from nlpik.experiments.runner import run_experiment
from nlpik.experiments.store import ResultStore

distributed = pytest.importorskip("distributed")
HERE = Path(__file__).resolve().parent
FAST_BUDGET = (
    "timeout_factor = 1.0\ntimeout_margin = 1.0\n"  # time_limit 0.5 s -> killed after 1.5 s
)


@pytest.fixture(scope="module")
def cluster():
    """Two single-threaded worker processes under nannies on 127.0.0.1, with the fake back ends."""
    import logging

    import dask
    from dask_helpers import FakeSolvers

    # As docs/dask.md advises for a scheduler started for nlpik: the client decides what runs again.
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        cl = distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",
            silence_logs=logging.CRITICAL,
        )
    client = distributed.Client(cl)
    client.register_plugin(FakeSolvers())
    yield cl, client
    client.close()
    cl.close()


def _n_workers(client, want: int, wait: float = 30.0) -> int:
    deadline = time.monotonic() + wait
    while (n := len(client.scheduler_info()["workers"])) < want and time.monotonic() < deadline:
        time.sleep(0.2)
    return n


def test_hung_case_is_timed_out_its_worker_restarted_and_the_run_goes_on(
    tmp_path, cluster, fake_solvers
):
    cl, client = cluster
    names = ("ipopt", "test-hang", "test-raise")
    solvers = "".join(f'[[solvers]]\nname = "{n}"\n\n' for n in names)
    cfg = load_config(
        chain3_config(tmp_path, solvers, targets=2, experiment=FAST_BUDGET),
        ["experiment.time_limit=0.5"],
    )
    before = set(client.scheduler_info()["workers"])
    t0 = time.perf_counter()
    res = run_experiment(
        cfg, tmp_path / "out", executor="dask", scheduler=cl.scheduler_address, progress=False
    )
    elapsed = time.perf_counter() - t0
    by = {label: g for label, g in res.results.groupby("solver_label")}
    assert len(res.results) == 6 and res.results.case_id.is_unique
    assert (by["test-hang"].status == "timeout").all()
    assert by["test-hang"].message.str.contains(r"killed after 1.5 s .* restarted").all()
    assert (by["test-hang"].solve_time == 1.5).all()
    assert by["ipopt"].success.all()
    assert (by["test-raise"].status == "error").all() and by["test-raise"].message.str.contains(
        "boom"
    ).all()
    assert elapsed < 40  # two hangs of 1.5 s and restarts, not 3600 s
    stats = json.loads((tmp_path / "out" / "run.json").read_text())["executor_stats"]
    assert stats["workers_restarted"] == 2 and stats["cases_timed"] == 4
    # the hung workers were replaced by new processes: the cluster is back to two workers
    assert _n_workers(client, 2) == 2
    assert set(client.scheduler_info()["workers"]) != before


def test_a_build_slower_than_the_case_limit_is_allowed_its_build_time(
    tmp_path, cluster, fake_solvers
):
    # each problem build takes 3 s on the workers, twice a case's budget (0.5 s x 1 + 1 s); the
    # build has its own allowance (build_timeout), so no case is taken for hung
    from dask_helpers import SlowBuilds

    cl, client = cluster
    client.register_plugin(SlowBuilds(3.0))
    try:
        cfg = load_config(
            chain3_config(
                tmp_path, '[[solvers]]\nname = "ipopt"\n', targets=2, experiment=FAST_BUDGET
            ),
            # a seed no other test uses: a problem of its own, built (slowly) on every worker
            ["experiment.time_limit=0.5", "experiment.build_timeout=30", "goal_sets[0].seed=977"],
        )
        res = run_experiment(
            cfg, tmp_path / "out", executor="dask", scheduler=cl.scheduler_address, progress=False
        )
    finally:
        client.unregister_worker_plugin(SlowBuilds.name)
    assert (res.results.status == "success").all(), res.results[["status", "message"]]
    stats = json.loads((tmp_path / "out" / "run.json").read_text())["executor_stats"]
    assert stats["workers_restarted"] == 0


def test_workers_serving_a_second_run_build_its_own_problems(tmp_path, cluster):
    # a scheduler's workers outlive a run: a second config under the same figure and goal-set
    # labels (pose goals instead of position goals) must not be solved with the first's problem
    cl, _ = cluster
    solvers = '[[solvers]]\nname = "ipopt"\n'
    first = load_config(
        chain3_config(tmp_path, solvers, targets=2), ['goal_sets[0].goals=["position:tip"]']
    )
    run = dict(executor="dask", scheduler=cl.scheduler_address, progress=False)
    a = run_experiment(first, tmp_path / "a", **run).results
    assert a["err_orientation"].isna().all()  # position goals only
    second = load_config(chain3_config(tmp_path, solvers, targets=2, name="again"))  # pose:tip
    b = run_experiment(second, tmp_path / "b", **run).results
    assert b["err_orientation"].notna().all() and b["success"].all()


def test_crashed_worker_marks_its_case_and_a_resumed_run_has_every_case_once(
    tmp_path, cluster, fake_solvers
):
    from dask_helpers import driver_command

    cl, client = cluster
    solvers = (
        '[[solvers]]\nname = "ipopt"\nsettings = { max_iter = [3, 5, 10, 20, 50, 100] }\n\n'
        '[[solvers]]\nname = "test-exit"\n\n'
        # 3 s of cases after the others
        '[[solvers]]\nname = "test-slow"\nsettings = { tol = [1, 2, 3] }\n'
    )
    cfg = chain3_config(tmp_path, solvers, targets=2)
    total = 2 * 10
    out = tmp_path / "run"
    args = [
        "run",
        str(cfg),
        "--out",
        str(out),
        "--scheduler",
        cl.scheduler_address,
        "--quiet",
        "--set",
        "experiment.chunk_size=1",
    ]
    run_and_kill(driver_command(str(HERE)) + args, out, 4)
    done_before = ResultStore(out).finished_ids()
    assert 4 <= len(done_before) < total
    assert _n_workers(client, 2) == 2  # crashed workers are back

    assert main(args + ["--resume"]) == 0
    res = pd.read_parquet(out / "results.parquet")
    assert len(res) == total and res.case_id.is_unique
    parts = sorted((out / "parts").glob("results-*.parquet"))
    counts = pd.concat(
        [pd.read_parquet(p, columns=["case_id"]) for p in parts]
    ).case_id.value_counts()
    assert (counts == 1).all() and len(
        counts
    ) == total  # no case stored twice, none run again after resume
    crashed = res[res.solver == "test-exit"]
    assert len(crashed) == 2 and (crashed.status == "error").all()
    assert crashed.message.str.contains("died while running this case").all()
    assert res[
        (res.solver == "ipopt") & res.solver_label.str.contains("max_iter=100")
    ].success.all()
    meta = json.loads((out / "run.json").read_text())
    assert meta["n_done"] == total and len(meta["resumed"]) == 1


@pytest.mark.slow
def test_case_stuck_with_the_interpreter_lock_held_is_timed_out(tmp_path, cluster, fake_solvers):
    from dask_helpers import SpinningSolver

    from nlpik.solvers import base

    base.register(SpinningSolver)
    try:
        cl, _ = cluster
        solvers = '[[solvers]]\nname = "ipopt"\n\n[[solvers]]\nname = "test-spin"\n'
        cfg = load_config(
            chain3_config(tmp_path, solvers, targets=1, experiment=FAST_BUDGET),
            ["experiment.time_limit=0.5"],
        )
        t0 = time.perf_counter()
        res = run_experiment(
            cfg, tmp_path / "out", executor="dask", scheduler=cl.scheduler_address, progress=False
        ).results
        spin = res[res.solver == "test-spin"]
        # the worker's own clock cannot run; faulthandler ends the process 5 s past the budget
        assert len(spin) == 1 and spin.status.iloc[0] == "timeout"
        assert "interpreter lock held" in spin.message.iloc[0]
        assert res[res.solver == "ipopt"].success.all()
        assert time.perf_counter() - t0 < 60
    finally:
        base._REGISTRY.pop(SpinningSolver.name, None)
