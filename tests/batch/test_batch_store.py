"""write_batch: parts on disk, nothing lost when interrupted, resume by target index."""

from __future__ import annotations

import os

import numpy as np
import pyarrow.parquet as pq
import pytest

from nlpik.batch import engine, read_batch, solve_batch, write_batch
from nlpik.batch.store import PartStore
from nlpik.batch.worker import BlockSolver
from nlpik.errors import BatchError
from nlpik.goals import random_reachable_goals
from nlpik.problem.builder import build_problem

TEMPLATE = ["pose:tip"]


@pytest.fixture(scope="module")
def batch(chain7):
    pr = build_problem(chain7, random_reachable_goals(chain7, TEMPLATE, 0)[0])
    P = np.array([pr.pack(random_reachable_goals(chain7, TEMPLATE, 900 + s)[0]) for s in range(50)])
    return pr, P, solve_batch(pr, P, starts="random")


def _same(a, b):
    np.testing.assert_array_equal(a.index, b.index)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.status, b.status)
    np.testing.assert_array_equal(a.iterations, b.iterations)
    for g in a.errors:
        for k in a.errors[g]:
            np.testing.assert_array_equal(a.errors[g][k], b.errors[g][k])


def test_the_file_holds_what_solve_batch_returns(batch, tmp_path):
    pr, P, want = batch
    out = tmp_path / "r.parquet"
    cols = {"tag": np.arange(len(P)) * 10}
    summary = write_batch(pr, P, out, starts="random", block=16, columns=cols)
    assert summary["targets"] == 50 and summary["success_rate"] == want.success_rate
    assert not (tmp_path / "r.parquet.parts").exists()
    got = read_batch(out)
    _same(got, want)
    assert got.meta["route"] == "compiled" and got.meta["block"] == 16
    np.testing.assert_array_equal(pq.read_table(out, columns=["tag"]).column(0), cols["tag"])


def test_an_interrupted_batch_keeps_its_blocks_and_resumes(batch, tmp_path, monkeypatch):
    pr, P, want = batch
    out = tmp_path / "r.parquet"
    real, written = PartStore.write, []

    def write_two(self, lo, hi, result, columns=None):
        if len(written) == 2:
            raise KeyboardInterrupt
        written.append((lo, hi))
        real(self, lo, hi, result, columns)

    monkeypatch.setattr(PartStore, "write", write_two)
    with pytest.raises(KeyboardInterrupt):
        write_batch(pr, P, out, starts="random", block=8)
    monkeypatch.setattr(PartStore, "write", real)
    parts = sorted(p.name for p in (tmp_path / "r.parquet.parts").glob("part-*.parquet"))
    assert len(parts) == 2 and not out.exists()  # no half-written results file
    with pytest.raises(BatchError, match="resume"):
        write_batch(pr, P, out, starts="random", block=8)
    with pytest.raises(BatchError, match="starts"):  # other terms: not the same batch
        write_batch(pr, P, out, starts="library", block=8, resume=True)
    summary = write_batch(pr, P, out, starts="random", block=13, resume=True)
    assert summary["resumed"] == 16 and summary["solved_now"] == 34
    _same(read_batch(out), want)


def test_a_worker_that_dies_keeps_every_finished_block(batch, tmp_path, monkeypatch):
    """Two forked workers, a block of 8 at a time; the one that takes block 3 (targets 24-31)
    dies there: the other goes on with the queue, the batch then ends
    with an error naming that block, the blocks finished by then are in parts, and a resume
    solves the rest to the uninterrupted answers."""
    pr, P, want = batch
    out = tmp_path / "r.parquet"
    monkeypatch.setattr(engine, "MIN_PER_WORKER", 1)
    real = BlockSolver._open

    def die_on_3(self, b, lo, hi):
        if b == 3:
            os._exit(9)  # killed, as by the OOM killer: no exception, no message
        return real(self, b, lo, hi)

    monkeypatch.setattr(BlockSolver, "_open", die_on_3)
    with pytest.raises(
        BatchError, match=r"1 batch worker\(s\) died \(exit code 9\) while solving blocks \[.*3"
    ):
        write_batch(pr, P, out, starts="random", block=8, workers=2, slots=8)
    kept = [
        tuple(int(x) for x in p.stem.split("-")[1:])
        for p in (tmp_path / "r.parquet.parts").glob("part-*.parquet")
    ]
    assert (24, 32) not in kept and not out.exists()
    assert len(kept) >= 7 - 3  # the dead worker held at most 3 blocks (8 slots, 8 a block)
    monkeypatch.setattr(BlockSolver, "_open", real)
    summary = write_batch(pr, P, out, starts="random", block=8, workers=2, slots=8, resume=True)
    done = sum(hi - lo for lo, hi in kept)
    assert summary["resumed"] == done and summary["solved_now"] == 50 - done
    _same(read_batch(out), want)


def test_a_bad_row_is_marked_in_the_file(batch, tmp_path):
    pr, P, _ = batch
    P = P.copy()
    P[[3, 30], 2] = np.nan
    with pytest.raises(BatchError, match=r"rows 3, 30"):
        write_batch(pr, P, tmp_path / "x.parquet")
    assert not (tmp_path / "x.parquet.parts").exists()  # refused before any work
    write_batch(pr, P, tmp_path / "x.parquet", bad_rows="mark", starts="random")
    got = read_batch(tmp_path / "x.parquet")
    assert list(got.statuses[[3, 30]]) == ["refused", "refused"]
    assert got.reason[3] == "bad input: non-finite target" and np.isnan(got.q[3]).all()
    assert got.success[np.setdiff1d(np.arange(50), [3, 30])].all()
