"""The stacked soft residual at fixed parameters, and the step cap, for Gauss–Newton style
back ends (dls, jacobian-transpose, zhao-badler)."""

from __future__ import annotations

import numpy as np

from nlpik.problem.problem import Problem


class Residual:
    """The stacked soft residual r(θ) (f = |r|²) and its Jacobian J = ∂r/∂θ at fixed parameters p,
    through the buffered ``residual_fn`` with p written once.  A call returns copies (r (m,),
    J (m, dof), f), which a caller may keep across trial steps; ``n`` counts the calls."""

    def __init__(self, problem: Problem, p: np.ndarray) -> None:
        self.fn = problem.fast("residual_fn")
        self.fn.inputs[1][:] = p
        self.n = 0

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """(r (m,), J (m, dof), f = |r|²) at joints q, as copies."""
        fn = self.fn
        fn.inputs[0][:] = q
        fn.eval()
        self.n += 1
        r = fn.nz_out[0].copy()
        return r, fn.outputs()[1].copy(), float(r @ r)


def cap_step(dq: np.ndarray, max_step: float | None) -> np.ndarray:
    """``dq`` scaled in place so that ‖dq‖∞ ≤ ``max_step`` (None: no cap); returns it."""
    if max_step is not None:
        big = float(np.max(np.abs(dq)))
        if big > max_step:
            dq *= max_step / big
    return dq
