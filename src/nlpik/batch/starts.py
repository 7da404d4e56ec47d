"""Where every attempt of every target of a batch starts, as a function of the target's index.

Three ways (``starts``):

- ``"random"``: the first attempt from the target's q0; attempt a ≥ 1 from uniform random joints
  within the limits (unlimited axes ±π) drawn from a counter-based hash of (seed, target index,
  a) — no generator state, so a target's starts do not depend on the block it is in, the worker
  that runs it or the targets before it.
- ``"shared"``: the first attempt from q0, attempt a from row a − 1 of the one table of seeded
  random starts that ``fastpath`` draws for every solve (``numpy.random.default_rng(seed)``), so
  each target is solved exactly as :func:`~nlpik.solvers.solve` solves it alone.
- ``"library"``: attempts 0 … ``neighbours`` − 1 from a seeded library of 16 384 random joint
  vectors (:class:`Library`), each limb from the configurations whose site comes nearest its
  goal (a k-d tree per goal on its site's frames; rank a: each goal's (a+1)-th nearest), the next
  attempts as ``"random"``; a q0 given by the caller replaces the first.  Nearness is the
  residual of the problem's position, orientation and pose goals at their built weights and
  scales (their residuals are linear in the site's frame, so the tree's distance is that residual
  exactly); other goal kinds do not steer the choice, and a problem with none of these kinds
  starts as ``"random"``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from nlpik.batch.judge import SiteFK

STARTS = ("random", "shared", "library")
#: Configurations in the start library (by default).
LIBRARY = 16384

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1, _M2 = np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB)


def _mix(z: np.ndarray) -> np.ndarray:
    """SplitMix64's finaliser (Steele, Lea & Flood 2014), on uint64 arrays (wrapping)."""
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


def hashed_uniform(seed: int, ids: np.ndarray, attempt: np.ndarray, n: int) -> np.ndarray:
    """Uniform numbers in [0, 1) ``(k, n)``: row i a function of (seed, ids[i], attempt[i])."""
    with np.errstate(over="ignore"):
        key = _mix(np.uint64(seed & 0xFFFFFFFFFFFFFFFF) + _GOLDEN)
        h = _mix(key ^ _mix(np.asarray(ids, np.uint64) + _GOLDEN))
        h = _mix(h ^ _mix(np.asarray(attempt, np.uint64) * _GOLDEN + _GOLDEN))
        z = _mix(h[:, None] + (np.arange(1, n + 1, dtype=np.uint64) * _GOLDEN)[None, :])
    return (z >> np.uint64(11)).astype(np.float64) * (1.0 / 9007199254740992.0)


class Starts:
    """Starts of a problem's targets: :meth:`first` and the restarts (call).  Targets are rows of
    the batch; ``index`` (one per row) is what the random starts are drawn from (default: the
    row)."""

    def __init__(
        self,
        problem,
        how: str = "random",
        seed: int = 0,
        library: int | None = None,
        neighbours: int = 8,
        index: np.ndarray | None = None,
    ) -> None:
        fig = problem.figure
        self.how, self.seed, self.dof = how, int(seed), problem.dof
        self.index = None if index is None else np.asarray(index, np.int64)
        self.rest = fig.rest.astype(float)
        self.lo = np.where(np.isfinite(fig.lower), fig.lower, -np.pi)
        self.hi = np.where(np.isfinite(fig.upper), fig.upper, np.pi)
        self.table = np.zeros((0, self.dof))
        self.library = None
        if how == "library":
            lib = Library(problem, library, seed)
            self.library = lib if lib.features else None
        self.neighbours = int(neighbours) if self.library is not None else 0

    def first(self, ids: np.ndarray, p: np.ndarray, q0: np.ndarray | None) -> np.ndarray:
        """Attempt 0's start of the targets ``ids``: ``q0`` ``(k, n)`` if given, else the
        nearest library configuration (``"library"``) or the rest pose."""
        if q0 is not None:
            return q0
        if self.neighbours:
            return self.library.nearest(p, np.zeros(len(ids), np.int64), self.neighbours)
        return np.broadcast_to(self.rest, (len(ids), self.dof)).copy()

    def __call__(self, ids: np.ndarray, attempt: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The starts of attempts ``attempt`` (≥ 1) of the targets ``ids`` (parameters ``p``)."""
        if self.how == "shared":
            need = int(attempt.max())
            if self.table.shape[0] < need:  # fastpath's table: rows drawn in order from one seed
                size = max(need, 64, 2 * self.table.shape[0])
                rng = np.random.default_rng(self.seed)
                self.table = np.array([rng.uniform(self.lo, self.hi) for _ in range(size)])
            return self.table[attempt - 1]
        u = hashed_uniform(
            self.seed, ids if self.index is None else self.index[ids], attempt, self.dof
        )
        out = self.lo + u * (self.hi - self.lo)
        near = attempt < self.neighbours
        if near.any():
            out[near] = self.library.nearest(p[near], attempt[near], self.neighbours)
        return out


class Library:
    """Seeded random joint vectors, and per position, orientation or pose goal a k-d tree over
    its site's frames there.

    A start is put together goal by goal: every coordinate of the figure is given to one goal —
    of the goals whose site's chain of joints holds it, the one with the shortest chain (the
    first in block order on a tie) — and taken from that goal's nearest library configuration;
    coordinates on no goal's chain keep the rest pose.  With one goal that is its nearest
    configuration.  With several it is each limb's own nearest: on the humanoid with four poses
    and a position, 8.7 iterations per target on average against 19.0 from the configuration
    nearest all five goals at once (a k-d tree in 39 dimensions, also 6× slower to query;
    2000 targets, same run).
    """

    def __init__(self, problem, size: int | None, seed: int) -> None:
        fig, p0 = problem.figure, problem.p0
        self.size = LIBRARY if size is None else int(size)
        rng = np.random.default_rng([int(seed), 0x5EED])
        self.Q = fig.random_q(rng, self.size)
        self.rest = fig.rest.astype(float)
        self.goals = []  # (p slice start, kind, √w, c_x, c_y, site, chain coordinates)
        for b in problem.blocks:
            kind, a = b.goal.kind, b.p_slice.start
            if b.hard or kind not in ("position", "orientation", "pose"):
                continue
            w = float(np.sqrt(max(p0[a], 0.0)))
            c = {"pose": p0[a + 10 : a + 12], "orientation": p0[a + 7 : a + 9]}.get(kind, (0, 0))
            chain = fig.chain_to(b.goal.site)
            coords = {k for j in chain for k in range(*fig.dof_slice(j).indices(fig.dof))}
            self.goals.append((a, kind, w, float(c[0]), float(c[1]), b.goal.site, coords))
        self.features = bool(self.goals)
        self.trees, self.owned = [], []
        if not self.goals:
            return
        fk = SiteFK(problem)
        P, R = fk(self.Q)
        for g, (_, kind, w, cx, cy, site, coords) in enumerate(self.goals):
            i = fk.column[site]
            parts = [w * P[:, i]] if kind in ("position", "pose") else []
            if kind in ("orientation", "pose"):
                parts += [w * cx * R[:, i, :, 0], w * cy * R[:, i, :, 1]]
            self.trees.append(cKDTree(np.hstack(parts)))
            mine = [k for k in sorted(coords) if self._owner(k) == g]
            self.owned.append(np.array(mine, dtype=np.int64))

    def _owner(self, k: int) -> int:
        """The goal that coordinate ``k`` is taken from: of the goals whose chain holds it, the
        one with the shortest chain (the first on a tie)."""
        cover = [h for h, x in enumerate(self.goals) if k in x[6]]
        return min(cover, key=lambda h: (len(self.goals[h][6]), h))

    def goal_features(self, g: int, p: np.ndarray) -> np.ndarray:
        """Goal ``g``'s features of the targets ``p`` ``(k, n_p)`` (as its tree's)."""
        a, kind, w, cx, cy, _, _ = self.goals[g]
        v = p[:, a + 1 :]
        parts = [w * v[:, 0:3]] if kind in ("position", "pose") else []
        if kind == "pose":
            parts += [w * cx * v[:, 3:6], w * cy * v[:, 6:9]]
        if kind == "orientation":
            parts += [w * cx * v[:, 0:3], w * cy * v[:, 3:6]]
        return np.hstack(parts)

    def nearest(self, p: np.ndarray, rank: np.ndarray, k: int) -> np.ndarray:
        """The start of rank ``rank`` (0: from each goal's nearest) of each target of ``p``, among
        each goal's ``k`` nearest configurations.  The search is approximate (within a factor 2
        of the true distances), and its answer for one rank depends on ``k``: the caller fixes
        ``k`` so that a target's starts do not depend on the targets queried with it."""
        out = np.broadcast_to(self.rest, (len(rank), self.rest.size)).copy()
        rows = np.arange(len(rank))
        for g, tree in enumerate(self.trees):
            if not self.owned[g].size:
                continue
            _, idx = tree.query(self.goal_features(g, p), k=k, eps=1.0)
            pick = idx.reshape(len(rank), k)[rows, rank]
            out[:, self.owned[g]] = self.Q[pick][:, self.owned[g]]
        return out
