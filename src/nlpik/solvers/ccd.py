"""``ccd``: cyclic coordinate descent for position goals (Wang & Chen 1991; Welman 1993), on
chains and trees.

One sweep visits every coordinate from the end effectors inward (reverse topological order) and
sets it to its exact one-dimensional optimum with everything else held.  Coordinate k carries the
position goals whose sites lie downstream of it; their objective Σ wᵢ|pᵢ − tᵢ|² as a function of
a turn φ about k's world axis n through its origin o is −2 A cos(φ − φ*) + const, with arms
aᵢ = pᵢ − o and bᵢ = tᵢ − o,

    φ* = atan2(Σ wᵢ n·(aᵢ×bᵢ),  Σ wᵢ (aᵢ·bᵢ − (n·aᵢ)(n·bᵢ))),

the classical "rotate the effector toward the target in the plane perpendicular to the axis",
summed over several effectors.  The limits are honoured exactly: the optimum over the feasible
interval is the copy of φ* inside it, or the better end (a ball joint's coordinates are turned
about the three axes of its parent-fixed frame, unclamped, and clipped to their box after the
turn: :meth:`~nlpik.kinematics.axes.JointAxes.turn`).  A prismatic coordinate slides to
Σ wᵢ n·(tᵢ − pᵢ)/Σ wᵢ, clamped.  Axes, origins and site positions come from the one FK
(:class:`~nlpik.kinematics.JointAxes`), evaluated once per sweep; within a sweep the sites
a coordinate carries are turned rigidly with it — exact, since that is what the coordinate does.

Only position goals (``takes``); no hard goals or linear constraints.  Stops when f ≤ ``tol``,
when a sweep improves f by less than ``ftol`` relatively, at ``max_iter`` sweeps or ``time_limit``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from nlpik.solvers import loop as iteration_loop
from nlpik.solvers.base import Solver, Takes, register
from nlpik.solvers.goals_met import GoalsMet
from nlpik.solvers.loop import IterationLoop
from nlpik.solvers.result import RawResult, Recorder, Status
from nlpik.solvers.turns import clamp_turn, position_targets, turn_angle, turn_terms
from nlpik.spatial.axis_angle import axis_angle_rows


@register
class CCDSolver(Solver):
    """Cyclic coordinate descent with the closed-form per-axis optimum and exact limits."""

    name = "ccd"
    description = (
        "cyclic coordinate descent, closed-form per axis, position goals on chains and trees"
    )
    family = "baseline"
    stops = iteration_loop.STOPS
    takes = Takes(goal_kinds=("position",), rows="none")
    settings: ClassVar[dict[str, Any]] = {
        **iteration_loop.SETTINGS,  # no objective threshold: stop when the goals are met
        "ftol": 1e-12,  # stop when a sweep lowers f by less than ftol · f
    }
    setting_help: ClassVar[dict[str, str]] = {
        **iteration_loop.HELP,
        "ftol": "stop when a sweep over the joints lowers f by less than ftol · f [-]",
    }

    def prepare(self, problem, st):
        """The joint axes function, goal sites, the goals each coordinate carries, sweep order."""
        fig = problem.figure
        axes = problem.kinematics.joint_axes()
        site_of_goal = np.array([fig.site_index[g.site] for g in problem.goals], dtype=int)
        # for each coordinate, the goals whose site it carries
        carried = []
        for k in range(fig.dof):
            moved = set(axes.moves_sites[k].tolist())
            carried.append(
                np.array([i for i, s in enumerate(site_of_goal) if s in moved], dtype=int)
            )
        order = [k for k in reversed(range(fig.dof)) if carried[k].size]
        return axes, site_of_goal, [c.tolist() for c in carried], order

    def run(self, problem, prepared, q0, p, st, recorder: Recorder) -> RawResult:
        """Sweep the coordinates, tip to root, turning each to its closed-form optimum."""
        axes, site_of_goal, carried, order = prepared
        lo, hi = problem.lbx, problem.ubx
        targets, w = position_targets(problem, p)
        loop = IterationLoop(st, GoalsMet(problem, p))
        q = np.clip(np.asarray(q0, dtype=float), lo, hi)

        # The sweep is scalar Python on lists of [x, y, z]: a coordinate carries few goal sites,
        # where numpy's per-call cost would dominate.
        _, origins, W, PS = axes(q)
        P = PS[:, site_of_goal].T.tolist()
        T = targets.T.tolist()
        wl = w.tolist()
        f = _objective(P, T, wl)
        recorder.record(q, f)
        qs = q.tolist()
        lol, hil = lo.tolist(), hi.tolist()
        ball = axes.ball.tolist()
        while loop.next(f, q):
            Ol, Wl = origins.T.tolist(), W.T.tolist()
            for k in order:
                gi = carried[k]
                n, o = Wl[k], Ol[k]
                if axes.revolute[k]:
                    num = den = scale = 0.0
                    for i in gi:
                        triple, dots, size = turn_terms(P[i], T[i], o, n)
                        num, den, scale = (
                            num + wl[i] * triple,
                            den + wl[i] * dots,
                            scale + wl[i] * size,
                        )
                    phi = turn_angle(num, den, scale)
                    if not ball[k]:
                        phi = clamp_turn(phi, lol[k] - qs[k], hil[k] - qs[k])
                    if phi != 0.0:
                        M = axis_angle_rows(n, phi)
                        for i in gi:
                            v = (P[i][0] - o[0], P[i][1] - o[1], P[i][2] - o[2])
                            P[i] = [
                                o[r] + M[r][0] * v[0] + M[r][1] * v[1] + M[r][2] * v[2]
                                for r in range(3)
                            ]
                        axes.turn(qs, k, phi)
                else:
                    num = sum(wl[i] * sum(n[c] * (T[i][c] - P[i][c]) for c in range(3)) for i in gi)
                    t = num / max(sum(wl[i] for i in gi), 1e-300)
                    t = min(max(t, lol[k] - qs[k]), hil[k] - qs[k])
                    for i in gi:
                        P[i] = [P[i][c] + t * n[c] for c in range(3)]
                    qs[k] += t
            q = np.clip(np.array(qs), lo, hi)
            qs = q.tolist()
            _, origins, W, PS = axes(q)
            P = PS[:, site_of_goal].T.tolist()
            f_new = _objective(P, T, wl)
            recorder.record(q, f_new)
            done = f - f_new <= st["ftol"] * f
            f = f_new
            if done:
                loop.stop(Status.LOCAL_MINIMUM, "sweep improvement below ftol")
                break
        return loop.result(
            q, n_f=loop.it + 1, n_grad=0, message=f"{loop.reason} after {loop.it} sweeps"
        )


def _objective(P, T, w) -> float:
    """Σ wᵢ |pᵢ − tᵢ|² over lists of [x, y, z]."""
    return sum(
        wi * ((p[0] - t[0]) ** 2 + (p[1] - t[1]) ** 2 + (p[2] - t[2]) ** 2)
        for p, t, wi in zip(P, T, w, strict=True)
    )
