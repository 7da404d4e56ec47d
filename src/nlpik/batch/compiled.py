"""The fast path's compiled loop over many targets at once: the batch's one link to its internals.

:class:`BlockLoop` takes what ``fastpath`` prepares for a problem — its compiled
``start(θ₀, P) -> X`` and ``run(X, P) -> X`` (``chunk`` iterations, early exit) and the parameter
vector P it fills with the limits, the tolerances and the settings — and calls them over k
targets per call with ``Function.map``: a C++ loop over the columns of one buffered call, no
Python per target.  A target's state X and parameters P are the rows of two arrays
(``(k, n_x)``, ``(k, n_par)``: the memory of CasADi's column-major matrices).

A mapped call costs about as much for a finished column as for a running one (about 1 µs a
chunk for the Panda, measured), so :meth:`BlockLoop.run` is handed only the rows still running:
they are copied into the buffers of maps of power-of-two sizes (k = 1000 runs as
512 + 256 + 128 + 64 + 32 + 8), so no map runs a column that is not asked for.

A batch runs in one form from its first target to its last (the compiled library's and the VM's
rounding differ, and the rows must not depend on which worker solved them when).  When the
library is not in the cache yet, ``fastpath`` runs in CasADi's VM while a background process
builds it; a batch of at least :data:`WAIT_FROM` targets waits for that build (the humanoid with
five goals: about 300 targets/s in the VM, 2400/s compiled, 20–30 s to build), a smaller one runs
in the VM.
"""

from __future__ import annotations

import time

import numpy as np

import nlpik.solvers  # noqa: F401  (the registry complete)
from nlpik.goals.verdict import MET as PROVED
from nlpik.goals.verdict import UNDECIDED
from nlpik.solvers.base import check_takes, get_solver, resolve_settings
from nlpik.solvers.fastpath.search import RESUME_EVERY
from nlpik.solvers.fastpath.step import JUDGE, MET, OPTIONS, RUNNING, STALLED, STATIONARY

__all__ = [
    "JUDGE",
    "MET",
    "PROVED",
    "RESUME_EVERY",
    "RUNNING",
    "STALLED",
    "STATIONARY",
    "UNDECIDED",
    "BlockLoop",
]

#: The largest map: a block runs in pieces of at most this many targets per call.
MAX_MAP = 4096
#: A batch of at least this many targets waits for a background build of the compiled library.
WAIT_FROM = 5000


class BlockLoop:
    """The compiled fast path of one problem, called on rows of targets.

    Attributes: ``n`` joints, ``m`` residual rows, ``n_x`` and ``n_par`` the lengths of X and P,
    ``n_p`` the problem's parameters (first in P), ``status``, ``verdict`` and ``iterations`` the
    indices of those entries in X (the verdict: the certificate's at X's point), ``judge`` the
    index of P's flag that makes an undecided verdict stop the loop with status ``JUDGE``,
    ``chunk`` iterations per call, ``certified`` whether the goal kinds give a certificate,
    ``scales`` the indices in p of the scales the first phase relaxes, ``scaled_rows`` the
    residual rows they multiply, ``settings`` the resolved fastpath settings, ``form`` the
    loop's (``"sx"``, ``"mx"``: compiled; ``"vm"``).
    """

    def __init__(self, problem, settings: dict | None = None, targets: int = 0) -> None:
        """Prepare (build or load from the disk cache) the fast path of ``problem`` for a batch
        of ``targets`` (from :data:`WAIT_FROM` on, it waits for a background build)."""
        cls = get_solver("fastpath")
        st = resolve_settings(cls, settings)
        backend = cls()
        check_takes(backend, problem, st)
        key = ("fastpath", backend.prepare_key(st))
        prepared = problem.cache.prepared(key, lambda: backend.prepare(problem, st))
        _switch(prepared, int(st["passes"]), targets >= WAIT_FROM)
        loop = prepared.loop
        self.settings = st
        self.n, self.m, self.n_x, self.n_par, self.n_p = (
            loop.n,
            loop.m,
            loop.n_x,
            loop.n_par,
            loop.n_p,
        )
        self.status, self.iterations = loop.status_index, loop.n_x - 1
        self.verdict, self.judge = loop.status_index - 1, int(prepared.judge)
        self.chunk, self.certified, self.compiled = loop.chunk, loop.certified, loop.compiled
        self.form = loop.form
        self.scales = np.array(prepared.scales, dtype=int)
        self.scaled_rows = np.array(prepared.scaled_rows, dtype=int)
        base = np.array(prepared.P, dtype=float)  # limits and tolerances in place
        base[prepared.opt] = [float(st[k]) for k in OPTIONS]
        self.base = base
        self._fns = (loop.start, loop.run)
        self._maps: dict[int, tuple] = {}

    def prepare(self, largest: int) -> None:
        """Build the maps of every power-of-two size up to ``largest`` now (about 8 ms each, per
        process: before workers are forked, so that they inherit them)."""
        size = 1
        while size <= min(largest, MAX_MAP):
            self._buffers(size)
            size *= 2

    def parameters(self, p: np.ndarray) -> np.ndarray:
        """P of every row of ``p`` ``(k, n_p)``: the problem's parameters, then the rest of P."""
        P = np.empty((p.shape[0], self.n_par))
        P[:] = self.base
        P[:, : self.n_p] = p
        return P

    def start(self, Q: np.ndarray, P: np.ndarray) -> np.ndarray:
        """X of every row: θ₀ = ``Q`` ``(k, n)`` clipped into the limits, r and J there."""
        return self._call(0, Q, P)

    def run(self, X: np.ndarray, P: np.ndarray) -> np.ndarray:
        """X after one compiled chunk of every row (each stops early when it is no longer
        running)."""
        return self._call(1, X, P)

    def _call(self, which: int, A: np.ndarray, P: np.ndarray) -> np.ndarray:
        k = A.shape[0]
        out = np.empty((k, self.n_x))
        at = 0
        while at < k:
            size = min(MAX_MAP, 1 << ((k - at).bit_length() - 1))
            bufs = self._buffers(size)
            a_in, p_in, x_out = bufs[2 * which + 2], bufs[2 * which + 3], bufs[-1]
            a_in[:] = A[at : at + size]
            p_in[:] = P[at : at + size]
            bufs[which][1]()
            out[at : at + size] = x_out
            at += size
        return out

    def _buffers(self, size: int) -> tuple:
        """(start evaluator, run evaluator, θ₀ in, P in, X in, P in, X out) for maps of ``size``."""
        got = self._maps.get(size)
        if got is None:
            q_in = np.zeros((size, self.n))
            x_in = np.zeros((size, self.n_x))
            p_in = np.zeros((size, self.n_par))
            x_out = np.zeros((size, self.n_x))
            evs = []
            for fn, first in zip(self._fns, (q_in, x_in), strict=True):
                mapped = fn.map(size)
                buf, ev = mapped.buffer()
                buf.set_arg(0, memoryview(first))
                buf.set_arg(1, memoryview(p_in))
                buf.set_res(0, memoryview(x_out))
                evs.append((buf, ev, mapped))  # the buffer and its map stay alive with it
            got = (evs[0], evs[1], q_in, p_in, x_in, p_in, x_out)
            self._maps[size] = got
        return got


def _switch(prepared, passes: int, wait: bool) -> None:
    """Switch ``prepared`` to its compiled library if a background build has made it — after
    waiting for that build when ``wait``."""
    job = prepared.loop.pending
    while wait and job is not None and job.running() and not job.ready():
        time.sleep(0.05)
    prepared.next_check = 0.0  # look now
    prepared.upgrade(passes)
