"""An nlpsol iteration callback that feeds a :class:`~nlpik.solvers.result.Recorder`."""

from __future__ import annotations

import casadi as ca
import numpy as np

from nlpik.solvers.result import Recorder


class IterationCallback(ca.Callback):
    """Receives nlpsol's outputs (x, f, g, ...) once per iteration and records x and f, through
    CasADi's buffer interface (no DM made of its six inputs at every iteration).

    One instance serves every solve of a prepared solver; set :attr:`recorder` before each.
    """

    def __init__(self, name: str, nx: int, ng: int, np_: int) -> None:
        ca.Callback.__init__(self)
        self.nx, self.ng, self.np_ = nx, ng, np_
        self.recorder: Recorder | None = None
        self.construct(name, {})

    def get_n_in(self):
        """Number of inputs: nlpsol's outputs."""
        return ca.nlpsol_n_out()

    def get_n_out(self):
        """Number of outputs: one."""
        return 1

    def get_name_in(self, i):
        """Name of input ``i``: nlpsol's output ``i``."""
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        """Name of the output."""
        return "ret"

    def get_sparsity_in(self, i):
        """Sparsity of input ``i``: dense vectors of the NLP's sizes, a scalar f."""
        n = ca.nlpsol_out(i)
        if n == "f":
            return ca.Sparsity.scalar()
        if n in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if n in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        if n == "lam_p":
            return ca.Sparsity.dense(self.np_)
        return ca.Sparsity(0, 0)

    def has_eval_buffer(self):
        """Yes: :meth:`eval_buffer` reads nlpsol's buffers in place."""
        return True

    def eval_buffer(self, arg, res):
        """Record x and f of this iteration (copied); return 1 (stop) if :meth:`stop` says so,
        else 0 (go on)."""
        if self.recorder is not None:
            f = np.frombuffer(arg[1], dtype=np.float64)[0]  # a dense scalar (get_sparsity_in)
            self.recorder.record(np.frombuffer(arg[0], dtype=np.float64), f)
        np.frombuffer(res[0], dtype=np.float64)[0] = 1.0 if self.stop() else 0.0
        return 0

    def stop(self) -> bool:
        """Whether to stop the solve after this iteration (here: never)."""
        return False
