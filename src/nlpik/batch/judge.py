"""The batch's judge: goal errors and success of many targets at once, on recomputed FK.

As :func:`nlpik.solvers.solve` judges one solve, :class:`BatchJudge` judges rows of joints, each
against its own targets: the FK of every row (the kinematics' own site FK, evaluated in CasADi's
virtual machine over a block per call — not the fast path's compiled copy, so the judge and the
loop share no generated code), each goal's error measures with array arithmetic
(:meth:`~nlpik.goals.base.Goal.errors_rows`), the joint-limit and constraint violations, and the
tolerances of the problem's measures.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from nlpik.goals.base import Goal
from nlpik.goals.frame_values import frames_at

#: Rows per mapped FK call (the last call of a block is padded).
FK_ROWS = 256


class SiteFK:
    """Positions and rotations of the sites the problem's goals read, at many joint vectors."""

    def __init__(self, problem) -> None:
        fig = problem.figure
        sites = sorted(
            {b.goal.site for b in problem.blocks if b.goal.site is not None},
            key=fig.site_index.__getitem__,
        )
        self.sites = tuple(sites)
        self.column = {s: i for i, s in enumerate(sites)}
        q = ca.SX.sym("q", problem.dof)
        P, R = problem.kinematics.sites_fn(q)  # the one FK definition, inlined and pruned
        idx = [fig.site_index[s] for s in sites]
        cols = [3 * i + k for i in idx for k in range(3)]
        outs = [P[:, idx] if idx else ca.SX(3, 0), R[:, cols] if cols else ca.SX(3, 0)]
        self.fn = ca.Function("judge_fk", [q], outs, ["q"], ["p", "R"])
        self.dof = problem.dof
        self._buf = None

    def __call__(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(p ``(k, S, 3)``, R ``(k, S, 3, 3)``) of the S sites at the rows of Q ``(k, dof)``."""
        k, S = Q.shape[0], len(self.sites)
        p_out, R_out = np.empty((k, S, 3)), np.empty((k, S, 3, 3))
        if S == 0 or k == 0:
            return p_out, R_out
        if self._buf is None:
            mapped = self.fn.map(FK_ROWS)
            buf, ev = mapped.buffer()
            q_in = np.zeros((FK_ROWS, self.dof))
            p_b, R_b = np.zeros((FK_ROWS, 3 * S)), np.zeros((FK_ROWS, 9 * S))
            buf.set_arg(0, memoryview(q_in))
            buf.set_res(0, memoryview(p_b))
            buf.set_res(1, memoryview(R_b))
            self._buf = (buf, ev, mapped, q_in, p_b, R_b)
        _, ev, _, q_in, p_b, R_b = self._buf
        for a in range(0, k, FK_ROWS):
            b = min(k, a + FK_ROWS)
            q_in[: b - a] = Q[a:b]
            ev()
            # column-major (3, S) and (3, 3S) per row:
            # p[i, s] at 3s + i, R[i, 3s + j] at 9s + 3j + i
            p_out[a:b] = p_b[: b - a].reshape(b - a, S, 3)
            R_out[a:b] = R_b[: b - a].reshape(b - a, S, 3, 3).transpose(0, 1, 3, 2)
        return p_out, R_out


class BatchJudge:
    """Goal errors, violations and success of rows of joints, each row against its own p."""

    def __init__(self, problem) -> None:
        self.problem = problem
        self.fk = SiteFK(problem)
        self.tol = dict(problem.tolerances)
        self.names = goal_columns(problem)

    def errors(self, Q: np.ndarray, p: np.ndarray) -> list[dict[str, np.ndarray]]:
        """Per goal (block order), each of its measures at every row: ``(k,)`` arrays."""
        P, R = self.fk(Q)
        out = []
        frames = None
        for b in self.problem.blocks:
            values = p[:, b.p_slice.start + 1 : b.p_slice.stop]
            site = b.goal.site
            if type(b.goal).errors_in is not Goal.errors_in:  # reads more than its site
                if frames is None:  # every site, links and CM, from the kinematics' own FK
                    frames = frames_at(self.problem.figure, Q)
                out.append(b.goal.errors_rows_in(values, frames))
            elif site is None:
                out.append(b.goal.errors_rows(values, None, None, Q))
            else:
                i = self.fk.column[site]
                out.append(b.goal.errors_rows(values, R[:, i], P[:, i], Q))
        return out

    def violations(self, Q: np.ndarray, p: np.ndarray) -> dict[str, np.ndarray]:
        """The largest violation of the joint limits, the linear rows and the hard-goal rows."""
        pr = self.problem
        k = Q.shape[0]
        bounds = np.maximum(0.0, np.maximum(pr.lbx - Q, Q - pr.ubx).max(axis=1, initial=0.0))
        out = {"bounds": bounds, "linear": np.zeros(k), "hard": np.zeros(k)}
        if pr.n_g and k:
            g = np.array(pr.g_fn.map(k)(Q.T, p.T)).T  # (k, n_g)
            viol = np.maximum(0.0, np.maximum(pr.lbg - g, g - pr.ubg))
            hard = np.ones(pr.n_g, bool)
            hard[pr.linear_rows] = False
            out["linear"] = viol[:, pr.linear_rows].max(axis=1, initial=0.0)
            out["hard"] = viol[:, hard].max(axis=1, initial=0.0)
        return out

    def __call__(self, Q: np.ndarray, p: np.ndarray) -> tuple[list[dict], dict, np.ndarray]:
        """(errors, violations, success) of the rows; rows with non-finite joints fail."""
        finite = np.isfinite(Q).all(axis=1)
        Qf = np.where(finite[:, None], Q, 0.0)
        errors = self.errors(Qf, p)
        viol = self.violations(Qf, p)
        ok = finite.copy()
        for errs, b in zip(errors, self.problem.blocks, strict=True):
            for measure, v in errs.items():
                v[~finite] = np.nan
                if not b.hard:
                    ok &= v <= self.tol.get(measure, np.inf)
        for v in viol.values():
            v[~finite] = np.nan
            ok &= v <= self.tol["constraint"]
        return errors, viol, ok

    def accept(self, Q: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Success alone (for attempts the compiled loop cannot certify)."""
        return self(Q, p)[2]


def goal_columns(problem) -> list[str]:
    """A unique label per goal (block order): its name, with ``#i`` where names repeat."""
    names = [b.goal.name for b in problem.blocks]
    return [f"{n}#{i}" if names.count(n) > 1 else n for i, n in enumerate(names)]
