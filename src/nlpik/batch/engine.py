"""Running a batch's blocks on every core: in this process, or in forked worker processes.

One worker solves the blocks in this process.  With more, the driver builds the
:class:`~nlpik.batch.worker.BlockSolver` (so the compiled code is loaded or built once), forks
the workers (each inherits it: nothing is pickled or compiled again), hands out block numbers on
a queue — a worker takes another whenever its slots have room — and receives each finished block
on the worker's own pipe, in whatever order they finish; ``on_block`` sees each exactly once.

Threads are not used: CasADi's buffered evaluators release the GIL, but two threads evaluating
mapped calls of the same compiled library at once corrupted the heap (measured, casadi 3.8.2);
processes share nothing.  A target's answer does not depend on where it runs (see
:mod:`.attempts`), so the results are the same for any number of workers.

A worker that dies (killed, out of memory) loses only the blocks it held: the others go on with
the queue, every finished block is handed to ``on_block``, and the batch then ends with a
:class:`~nlpik.errors.BatchError` naming the lost blocks (a resume solves them).  Ctrl-C in the
driver stops the workers; the blocks handed over by then are kept.
"""

from __future__ import annotations

import fcntl
import gc
import multiprocessing as mp
import os
import signal
import traceback
from collections.abc import Callable
from multiprocessing.connection import wait
from pathlib import Path

from nlpik.batch.worker import BlockSolver, Job
from nlpik.errors import BatchError

#: The smallest block the tail of a batch is cut into.
MIN_TAIL = 256
#: The fewest targets per worker process: a smaller batch runs on fewer of them (forking and
#: starting a worker costs 10–30 ms, the time of 200–600 Panda targets; measured).
MIN_PER_WORKER = 2048
#: The solver a forked worker inherits from the driver (set just before forking).
_INHERITED: dict = {}


def workers_for(targets: int, workers: int) -> int:
    """The worker processes a batch of ``targets`` runs on: at most ``workers``, at least one,
    at most one per :data:`MIN_PER_WORKER` targets."""
    return max(1, min(workers, targets // MIN_PER_WORKER))


def blocks_of(
    todo: list[tuple[int, int]], block: int, workers: int = 1
) -> list[tuple[int, int, int]]:
    """Blocks (b, lo, hi) of at most ``block`` targets covering the ranges ``todo`` [lo, hi);
    b numbers them from 0.  With several workers the last ``2 × workers`` blocks are cut in
    quarters (of at least :data:`MIN_TAIL` targets), so that no worker idles long while another
    finishes a whole block."""
    spans = [(a, min(hi, a + block)) for lo, hi in todo for a in range(lo, hi, block)]
    if workers > 1:
        head, tail = spans[: -2 * workers], spans[-2 * workers :]
        cut = []
        for lo, hi in tail:
            step = max(MIN_TAIL, -(-(hi - lo) // 4))
            cut += [(a, min(hi, a + step)) for a in range(lo, hi, step)]
        spans = head + cut
    return [(b, lo, hi) for b, (lo, hi) in enumerate(spans)]


def run_blocks(
    job: Job,
    blocks: list[tuple[int, int, int]],
    on_block: Callable,
    workers: int = 1,
    solver: BlockSolver | None = None,
) -> None:
    """Solve ``blocks`` of ``job`` on ``workers`` processes; ``on_block(lo, hi, result)`` gets
    every finished block (in the order they finish)."""
    solver = BlockSolver(job) if solver is None else solver
    if workers <= 1 or len(blocks) <= 1:
        it = iter(blocks)
        for b, res in solver.blocks(lambda: next(it, None)):
            _, lo, hi = blocks[b]
            on_block(lo, hi, res)
        return
    _forked(solver, blocks, on_block, min(workers, len(blocks)))


def _forked(solver: BlockSolver, blocks, on_block, workers: int) -> None:
    ctx = mp.get_context("fork")
    tasks = ctx.Queue()
    for blk in blocks:
        tasks.put(blk)
    for _ in range(workers):
        tasks.put(None)
    _INHERITED["solver"] = solver
    # the workers' collectors leave the inherited objects alone (copy on write); no collection
    # first: it took 70-90 ms of the driver per batch (Panda, 88 k objects), more than a fork
    gc.freeze()
    procs, pipes = [], []
    try:
        for w in range(workers):
            # a pipe per worker: send() has written the message when it returns (a Queue's
            # feeder thread dies unflushed with a killed worker, and with it the block it took)
            reader, writer = ctx.Pipe(duplex=False)
            _widen(writer)
            proc = ctx.Process(target=_worker, args=(w, tasks, writer), daemon=True)
            proc.start()
            writer.close()
            procs.append(proc)
            pipes.append(reader)
    finally:
        gc.unfreeze()
        _INHERITED.clear()
    taken: dict[int, int] = {}  # block -> worker
    lost: list[int] = []  # blocks of workers that died
    codes: list = []
    left, live = len(blocks), dict(enumerate(pipes))
    try:
        while left and live:
            for conn in wait(list(live.values()), timeout=1.0):
                w = pipes.index(conn)
                try:
                    msg = conn.recv()
                except EOFError:  # the worker is gone: the others go on with the queue
                    procs[w].join(timeout=5)
                    codes.append(procs[w].exitcode)
                    mine = sorted(b for b, at in taken.items() if at == w)
                    lost += mine
                    left -= len(mine)
                    for b in mine:
                        taken.pop(b)
                    live.pop(w)
                    continue
                kind = msg[0]
                if kind == "took":
                    taken[msg[1]] = w
                elif kind == "done":
                    b, res = msg[1], msg[2]
                    taken.pop(b, None)
                    _, lo, hi = blocks[b]
                    on_block(lo, hi, res)
                    left -= 1
                elif kind == "end":
                    live.pop(w)
                else:  # "fatal": the worker could not start
                    raise BatchError(f"a batch worker failed: {msg[1]}")
        if lost or left:
            raise BatchError(
                f"{len(codes)} batch worker(s) died (exit code {codes[0] if codes else None}) "
                f"while solving blocks {sorted(lost)[:10]}"
                f"{f' ({left} more blocks unsolved)' if left else ''}; every finished block is "
                "kept — run again to resume"
            )
    finally:
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(timeout=5)
        for conn in pipes:
            conn.close()
        tasks.close()


def _widen(conn) -> None:
    """Give the pipe the system's largest buffer (1 MiB here; 64 KiB by default), so that a
    worker's send of a finished block (0.78 MiB for 4096 Panda targets) returns without waiting
    for the driver to be scheduled and read it: on a loaded machine the workers spent 6 % of
    their wall time blocked in send."""
    try:
        size = int(Path("/proc/sys/fs/pipe-max-size").read_text())
        fcntl.fcntl(conn.fileno(), fcntl.F_SETPIPE_SZ, size)
    except (OSError, ValueError, AttributeError):  # not Linux, or not allowed: the default
        pass


def _worker(w: int, tasks, out) -> None:
    """A worker process: solve the blocks taken from ``tasks``, report them on the pipe
    ``out``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the driver's to handle
    try:
        solver = _INHERITED["solver"]

        def take():
            blk = tasks.get()
            if blk is not None:
                out.send(("took", blk[0], w))
            return blk

        for b, res in solver.blocks(take):
            out.send(("done", b, res))
        out.send(("end",))
    except BaseException:  # noqa: BLE001  (reported to the driver, which ends the batch)
        out.send(("fatal", traceback.format_exc(limit=5)))
    finally:
        out.close()
        os._exit(0)
