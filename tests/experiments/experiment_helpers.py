"""Helpers of the experiment tests: small chain-3 configs, frame comparison, fake back ends.

A module of its own (not conftest) so that tests import it by a name no other test folder uses.

The fake back ends are registered only for the tests that ask for the ``fake_solvers`` fixture
and removed afterwards, so no other test (a contract test looping over every registered back end,
say) ever sees them.  Process workers are forked (Linux), so they see them too; a Dask
LocalCluster with ``processes=False`` shares this process's registry.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pandas as pd

from nlpik.experiments.columns import TIMING_COLUMNS
from nlpik.solvers.base import Solver


def chain3_config(
    tmp_path: Path,
    solvers: str | None = None,
    targets: int = 3,
    extra: str = "",
    experiment: str = "",
    name: str = "chain3",
) -> Path:
    """A config on chain-3 (pose goal on the tip) written to ``tmp_path/<name>.toml``."""
    solvers = (
        solvers
        if solvers is not None
        else """
[[solvers]]
name = "ipopt"
settings = { max_iter = [3, 100] }

[[solvers]]
name = "ipopt-lbfgs"
"""
    )
    text = f"""
[experiment]
name = "{name}"
time_limit = 5.0
chunk_size = 2
{experiment}

[[figures]]
name = "chain-3"

[[goal_sets]]
name = "tip"
goals = ["pose:tip"]
targets = {targets}
seed = 11

{extra}
{solvers}
"""
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def comparable(df: pd.DataFrame, drop=TIMING_COLUMNS) -> pd.DataFrame:
    """``df`` without timing/worker columns (and history's ``elapsed``), index reset."""
    cols = [c for c in df.columns if c not in set(drop) | {"elapsed"}]
    out = df[cols].reset_index(drop=True).copy()
    if "q" in out:
        out["q"] = out["q"].map(lambda a: tuple(float(x) for x in a))
    return out


class _Fake(Solver):
    family = "test"
    description = "test double"


class RaisingSolver(_Fake):
    name = "test-raise"

    def run(self, problem, prepared, q0, p, settings, recorder):
        raise RuntimeError("boom from the fake back end")


class HangingSolver(_Fake):
    name = "test-hang"

    def run(self, problem, prepared, q0, p, settings, recorder):
        time.sleep(3600)


class ExitingSolver(_Fake):
    name = "test-exit"

    def run(self, problem, prepared, q0, p, settings, recorder):
        os._exit(1)


class SlowSolver(_Fake):
    """Takes half a second and returns its start: a case that keeps a run going for a while."""

    name = "test-slow"

    def run(self, problem, prepared, q0, p, settings, recorder):
        from nlpik.solvers.result import RawResult, Status

        time.sleep(0.5)
        return RawResult(q0, Status.MAX_ITER, "slow")


class FreezeCountSolver(_Fake):
    """Returns its start, with the number of objects the garbage collector leaves alone."""

    name = "test-freeze-count"

    def run(self, problem, prepared, q0, p, settings, recorder):
        import gc

        from nlpik.solvers.result import RawResult, Status

        return RawResult(q0, Status.MAX_ITER, "frozen", message=f"{gc.get_freeze_count()}")


FAKES = (RaisingSolver, HangingSolver, ExitingSolver, SlowSolver, FreezeCountSolver)


def run_and_kill(argv: list[str], out: Path, parts: int, timeout: float = 60.0) -> None:
    """Start ``argv`` (a command that writes a run directory ``out``) and SIGKILL it once
    ``parts`` results parts are on disk; fails if it ends first."""
    proc = subprocess.Popen(
        argv,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=dict(os.environ, PYTHONUNBUFFERED="1"),
    )
    try:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and proc.poll() is None:
            if (out / "parts").is_dir() and len(
                list((out / "parts").glob("results-*.parquet"))
            ) >= parts:
                break
            time.sleep(0.01)
        assert proc.poll() is None, (
            f"the run ended before it could be killed: {proc.stderr.read().decode()}"
        )
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
