"""Two ``nlpik run`` into one output folder: the second is refused at once with one line naming
the first (never interleaved), a killed run leaves no lock behind (``--resume`` goes on), and the
lock survives the folder being moved aside."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from dask_helpers import driver_command
from experiment_helpers import chain3_config, run_and_kill

from nlpik.cli import main
from nlpik.experiments.run_lock import RunLock, RunLocked, lock_path

HERE = Path(__file__).resolve().parent
SLOW = '[[solvers]]\nname = "test-slow"\n'  # 0.5 s a case


def _wait_for(path: Path, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not path.exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    assert path.exists(), path


def test_a_second_run_into_the_same_folder_is_refused_and_the_first_completes(
    tmp_path, capsys, fake_solvers
):
    cfg = chain3_config(tmp_path, SLOW, targets=4)
    out = tmp_path / "run"
    first = subprocess.Popen(
        [*driver_command(str(HERE)), "run", str(cfg), "--out", str(out), "--quiet"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        _wait_for(out / "cases.parquet")
        assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "being written by another nlpik run (pid " in err[0], err
        assert f"pid {first.pid} " in err[0] and "choose another --out" in err[0]
        # --resume is refused the same way while the first holds the folder
        assert main(["run", str(cfg), "--out", str(out), "--resume", "--quiet"]) == 2
        assert first.wait(60) == 0, first.stderr.read().decode()
    finally:
        if first.poll() is None:
            first.kill()
    res = pd.read_parquet(out / "results.parquet")
    assert len(res) == 4 and res.case_id.is_unique and (res.worker == "serial").all()
    assert not lock_path(out).exists()  # removed when the run ended


def test_a_killed_run_leaves_no_lock_and_resume_completes_it(tmp_path, fake_solvers):
    cfg = chain3_config(tmp_path, SLOW, targets=6)
    cfg.write_text(cfg.read_text().replace("chunk_size = 2", "chunk_size = 1"))
    out = tmp_path / "run"
    argv = [*driver_command(str(HERE)), "run", str(cfg), "--out", str(out), "--quiet"]
    run_and_kill(argv, out, 2)
    assert lock_path(out).exists()  # the file is left, but the kernel dropped the lock
    assert subprocess.run([*argv, "--resume"], capture_output=True).returncode == 0
    res = pd.read_parquet(out / "results.parquet")
    assert len(res) == 6 and res.case_id.is_unique


def test_the_lock_is_beside_the_folder_and_one_holder_at_a_time(tmp_path):
    out = tmp_path / "runs" / "x"
    assert lock_path(out) == (tmp_path / "runs" / ".x.lock").resolve()
    with RunLock(out):
        with pytest.raises(RunLocked, match=f"pid {os.getpid()} "):
            RunLock(out).__enter__()
        out.mkdir(parents=True)
        out.rename(tmp_path / "runs" / "x.old")  # a finished run moved aside: still held
        with pytest.raises(RunLocked):
            RunLock(out).__enter__()
    with RunLock(out):  # released: the next run takes it
        pass
    code = f"from nlpik.experiments.run_lock import RunLock; RunLock({str(out)!r}).__enter__()"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
