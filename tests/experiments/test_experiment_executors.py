"""Executors: a case that raises, hangs or kills its worker is marked and the run goes on; the
process pool and a Dask LocalCluster give the serial executor's results (timing aside)."""

from __future__ import annotations

import sys
import time

import pandas as pd
import pytest
from experiment_helpers import chain3_config, comparable

from nlpik.experiments.config import load_config
from nlpik.experiments.runner import run_experiment

FAILING = """
[[solvers]]
name = "ipopt"

[[solvers]]
name = "test-raise"

[[solvers]]
name = "test-hang"

[[solvers]]
name = "test-exit"
"""


def test_process_pool_marks_raise_hang_and_crash(tmp_path, fake_solvers):
    cfg = load_config(
        chain3_config(
            tmp_path, FAILING, targets=2, experiment="timeout_factor = 1.0\ntimeout_margin = 1.0\n"
        ),
        ["experiment.time_limit=0.5"],
    )
    t0 = time.perf_counter()
    res = run_experiment(
        cfg, tmp_path / "out", executor="process", workers=2, progress=False
    ).results
    elapsed = time.perf_counter() - t0
    assert len(res) == 2 * 4
    by = {label: g for label, g in res.groupby("solver_label")}
    assert by["ipopt"].success.all() and (by["ipopt"].status == "success").all()
    assert (by["test-raise"].status == "error").all()
    assert by["test-raise"].message.str.contains("boom from the fake back end").all()
    assert (by["test-hang"].status == "timeout").all()
    assert by["test-hang"].message.str.contains(r"killed after 1.5 s").all()
    assert (by["test-exit"].status == "error").all()
    assert by["test-exit"].message.str.contains("died while running this case").all()
    assert by["test-exit"].message.str.contains("exit code 1").all()
    assert not res[res.solver_label != "ipopt"].success.any()
    assert elapsed < 30  # two hangs of 1.5 s each, not 3600 s
    workers = set(res.worker)
    assert len(workers) > 2  # crashed and killed workers were replaced


def test_process_pool_allows_a_slow_build_its_build_time(tmp_path, monkeypatch):
    # each problem build takes 3 s in the (forked) workers, twice a case's budget (0.5 s x 1 +
    # 1 s); the first case of a problem has the build allowance too, so none is killed as hung
    from nlpik.experiments import worker

    original = worker.build
    monkeypatch.setattr(worker, "build", lambda spec: (time.sleep(3.0), original(spec))[1])
    cfg = load_config(
        chain3_config(
            tmp_path,
            '[[solvers]]\nname = "ipopt"\n',
            targets=2,
            experiment="timeout_factor = 1.0\ntimeout_margin = 1.0\nbuild_timeout = 30.0",
        ),
        ["experiment.time_limit=0.5"],
    )
    res = run_experiment(cfg, tmp_path / "out", executor="process", workers=2, progress=False)
    assert (res.results.status == "success").all(), res.results[["status", "message"]]


def test_serial_marks_a_raising_case_and_goes_on(tmp_path, fake_solvers):
    solvers = '[[solvers]]\nname = "test-raise"\n\n[[solvers]]\nname = "ipopt"\n'
    res = run_experiment(
        load_config(chain3_config(tmp_path, solvers, targets=2)), tmp_path / "out", progress=False
    ).results
    assert (res[res.solver == "test-raise"].status == "error").all()
    assert res[res.solver == "ipopt"].success.all() and len(res) == 4


def test_process_results_equal_serial(tmp_path):
    path = chain3_config(tmp_path, targets=3)
    serial = run_experiment(load_config(path), tmp_path / "serial", progress=False)
    pool = run_experiment(
        load_config(path), tmp_path / "pool", executor="process", workers=2, progress=False
    )
    pd.testing.assert_frame_equal(comparable(serial.results), comparable(pool.results))
    assert set(pool.results.worker) <= {"process-0", "process-1"}
    hs = pd.read_parquet(tmp_path / "serial" / "history.parquet")
    hp = pd.read_parquet(tmp_path / "pool" / "history.parquet")
    pd.testing.assert_frame_equal(comparable(hs), comparable(hp))
    # each worker built the one problem at most once
    assert (pool.results.build_time > 0).sum() <= 2


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="workers are forked on Linux")
def test_forked_workers_collector_leaves_the_parents_objects_alone(tmp_path, fake_solvers):
    import gc

    path = chain3_config(tmp_path, '[[solvers]]\nname = "test-freeze-count"\n', targets=2)
    res = run_experiment(
        load_config(path), tmp_path / "pool", executor="process", workers=2, progress=False
    ).results
    assert gc.get_freeze_count() == 0  # the parent froze its objects only while forking
    inherited = len(gc.get_objects())
    counts = [int(m) for m in res.message]
    assert len(counts) == 2 and min(counts) > inherited // 2, (counts, inherited)
    # a caller's own freeze stays in place
    gc.freeze()
    try:
        frozen = gc.get_freeze_count()
        run_experiment(
            load_config(path), tmp_path / "again", executor="process", workers=1, progress=False
        )
        assert gc.get_freeze_count() >= frozen > 0
    finally:
        gc.unfreeze()


@pytest.fixture(scope="module")
def dask_cluster():
    distributed = pytest.importorskip("distributed")
    import logging

    cluster = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=False,
        dashboard_address="127.0.0.1:0",
        silence_logs=logging.ERROR,
    )
    yield cluster
    cluster.close()


def test_dask_local_cluster_equals_serial_and_marks_errors(tmp_path, dask_cluster, fake_solvers):
    solvers = """
[[solvers]]
name = "ipopt"
settings = { max_iter = [3, 100] }

[[solvers]]
name = "test-raise"
"""
    path = chain3_config(tmp_path, solvers, targets=3)
    serial = run_experiment(load_config(path), tmp_path / "serial", progress=False)
    dask = run_experiment(
        load_config(path),
        tmp_path / "dask",
        executor="dask",
        scheduler=dask_cluster.scheduler_address,
        progress=False,
    )
    pd.testing.assert_frame_equal(comparable(serial.results), comparable(dask.results))
    assert dask.results.worker.str.startswith("dask-").all()
    raised = dask.results[dask.results.solver == "test-raise"]
    assert (raised.status == "error").all() and raised.message.str.contains("boom").all()
    assert dask.results[dask.results.solver_label == "ipopt[max_iter=100]"].success.all()


def test_dask_executor_starts_its_own_local_cluster(tmp_path):
    solvers = '[[solvers]]\nname = "ipopt"\n'
    res = run_experiment(
        load_config(chain3_config(tmp_path, solvers, targets=2)),
        tmp_path / "out",
        executor="dask",
        workers=2,
        progress=False,
        dask_processes=False,
    )
    assert res.n_done == 2 and res.results.success.all()
    assert res.results.worker.str.startswith("dask-").all()


def _stats(out):
    import json

    meta = json.loads((out / "run.json").read_text())
    return meta["executor_stats"], meta["wall_time"]


def test_dask_sends_batches_and_every_executor_reports_case_times(tmp_path, dask_cluster):
    solvers = '[[solvers]]\nname = "dls"\n\n[[solvers]]\nname = "ipopt"\n'
    path = chain3_config(tmp_path, solvers, targets=20)
    n = 40
    serial = run_experiment(load_config(path), tmp_path / "serial", progress=False)
    pool = run_experiment(
        load_config(path), tmp_path / "pool", executor="process", workers=2, progress=False
    )
    dask = run_experiment(
        load_config(path),
        tmp_path / "dask",
        executor="dask",
        scheduler=dask_cluster.scheduler_address,
        progress=False,
    )
    for res in (pool, dask):
        pd.testing.assert_frame_equal(comparable(serial.results), comparable(res.results))
    stats, _ = _stats(tmp_path / "dask")
    assert stats["cases_timed"] == n and stats["tasks"] < n / 2  # batches, not one task per case
    for out, workers in ((tmp_path / "serial", 1), (tmp_path / "pool", 2), (tmp_path / "dask", 2)):
        stats, wall = _stats(out)
        assert stats["cases_timed"] == n
        # the workers' case times fit in the run: at most `workers` cases at a time
        assert 0 < stats["case_wall_s"] <= workers * wall
        assert 0 < stats["case_cpu_s"] <= stats["case_wall_s"] * 1.01
        assert 0 < stats["median_case_wall_s"] <= stats["case_wall_s"] / n * 10
