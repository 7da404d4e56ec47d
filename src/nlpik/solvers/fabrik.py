"""``fabrik``: Forward And Backward Reaching IK (Aristidou & Lasenby 2011) for position goals on
chains and trees, adapted to joint-angle figures.

FABRIK proper works on joint *positions*.  Its backward pass puts each end effector on its
target and walks to the root, placing every joint on the line to its old position at the
segment's length; at a sub-base (a joint with several goal-carrying branches) the candidates
from the branches are averaged.  Its forward pass pins the root and walks out again, and joint
constraints are imposed in that pass by re-orienting each segment into what its joint allows.

nlpik figures are joint-*angle* models (hinges and 2–3-axis joints about arbitrary axes, with
limits), so this module is a hybrid, and says so:

1. **Points** — the origins of the joints on the goal chains and the goal sites, from the one FK
   at the current θ; segment lengths are the current distances (rigid, except across a
   prismatic joint, which keeps its current length for the pass).
2. **Backward pass** — unchanged FABRIK: leaves on their targets, then toward the root, with
   sub-base positions the goal-weighted centroid of the branch candidates.
3. **Forward pass in joint space** — from the root out, each joint turns about its own axes (the
   closed-form per-axis optimum of :func:`~nlpik.solvers.turns.best_turn`, clamped to the
   limits; ``fit_cycles`` cycles over a multi-axis joint's axes) so that the points of its subtree,
   as its ancestors have already moved them, come as close as they can to their backward-pass
   positions (weighted by the goal weight each carries); a prismatic axis slides by projection.
   The root stays pinned because the kinematics pin it.  Fitting to the whole subtree, not only
   the next joint, matters: with only the child point a hinge asked for an out-of-plane direction,
   or a twist axis along its segment, gets no useful signal — measured, that version stalled on
   chain-7 (0/10) and on the humanoid's two hands (0/10); the subtree version solves both.
4. Repeat.  The objective is not monotone; the best θ seen is returned.

So the backward pass is FABRIK's, the forward pass is a per-joint least-squares fit that makes
each iterate a valid, limit-respecting joint vector.  On a planar chain of z hinges the fit of a
joint is exact for its next segment and the method behaves like plain FABRIK.  Position goals
only (``takes``); no hard goals or linear constraints.  Stops when f ≤ ``tol``, after
``patience`` iterations without a relative improvement of ``ftol`` on the best f, at ``max_iter``
or ``time_limit``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from nlpik.solvers import loop as iteration_loop
from nlpik.solvers.base import Solver, Takes, register
from nlpik.solvers.goals_met import GoalsMet
from nlpik.solvers.loop import IterationLoop
from nlpik.solvers.result import RawResult, Recorder, Status
from nlpik.solvers.turns import best_turn, clamp_turn, position_targets
from nlpik.spatial.axis_angle import axis_angle_matrix


class _Skeleton:
    """The FABRIK point tree: the joints on the goal chains (topological order), then one leaf
    point per goal.  ``parent[i]`` is a point index or −1; ``subtree[i]`` the points below joint
    point i; ``dofs[i]`` its coordinates."""

    def __init__(self, problem) -> None:
        fig = problem.figure
        goals = list(problem.goals)
        used = sorted({fig.joint_index[j] for g in goals for j in fig.chain_to(g.site)})
        self.joints = np.array(used, dtype=int)
        point_of = {ji: i for i, ji in enumerate(used)}
        parent = [
            point_of[fig.joint_index[fig.joints[ji].parent]] if fig.joints[ji].parent else -1
            for ji in used
        ]
        self.goal_sites = np.array([fig.site_index[g.site] for g in goals], dtype=int)
        for g in goals:
            sp = fig.site(g.site).parent
            parent.append(point_of[fig.joint_index[sp]] if sp is not None else -1)
        self.parent = np.array(parent, dtype=int)
        self.n_joints = len(used)
        n = len(parent)
        self.children = [np.flatnonzero(self.parent == i) for i in range(n)]
        below: list[set] = [set() for _ in range(n)]
        for i in reversed(range(n)):
            if parent[i] >= 0:
                below[parent[i]] |= below[i] | {i}
        self.subtree = [np.array(sorted(b), dtype=int) for b in below[: self.n_joints]]
        self.dofs = [
            range(fig.dof_slice(fig.joints[ji].name).start, fig.dof_slice(fig.joints[ji].name).stop)
            for ji in used
        ]
        self.has_parent = self.parent >= 0

    def weights(self, w: np.ndarray) -> np.ndarray:
        """Goal weight carried by each point, for goal weights ``w``."""
        out = np.zeros(len(self.parent))
        out[self.n_joints :] = w
        for i in reversed(range(len(self.parent))):
            if self.parent[i] >= 0:
                out[self.parent[i]] += out[i]
        return out


@register
class FabrikSolver(Solver):
    """FABRIK's backward pass on joint positions, its forward pass as a per-joint angle fit."""

    name = "fabrik"
    description = (
        "FABRIK (Aristidou & Lasenby): backward pass on positions, forward pass as a joint-angle "
        "fit"
    )
    family = "baseline"
    stops = iteration_loop.STOPS
    takes = Takes(goal_kinds=("position",), rows="none")
    settings: ClassVar[dict[str, Any]] = {
        **iteration_loop.SETTINGS,  # no objective threshold: stop when the goals are met
        "fit_cycles": 1,  # cycles over a multi-axis joint's axes in the forward fit
        "ftol": 1e-9,  # relative improvement of the best f that resets the patience count
        "patience": 10,  # iterations without such an improvement before stopping
    }
    setting_help: ClassVar[dict[str, str]] = {
        **iteration_loop.HELP,
        "fit_cycles": (
            "cycles over a multi-axis joint's axes when fitting its angles to the moved chain [-]"
        ),
        "ftol": "relative improvement of the best f that resets the patience count [-]",
        "patience": "iterations without such an improvement before stopping [-]",
    }

    def prepare(self, problem, st):
        """The joint axes function and the goal chains' skeleton."""
        return problem.kinematics.joint_axes(), _Skeleton(problem)

    def run(self, problem, prepared, q0, p, st, recorder: Recorder) -> RawResult:
        """FABRIK backward passes, each followed by a joint-angle fit; the best pose wins."""
        axes, sk = prepared
        lo, hi = problem.lbx, problem.ubx
        targets, w = position_targets(problem, p)
        wp = sk.weights(w)
        loop = IterationLoop(st, GoalsMet(problem, p))
        q = np.clip(np.asarray(q0, dtype=float), lo, hi)

        def state(q):
            PL, origins, W, PS = axes(q)
            X = np.hstack([PL[:, sk.joints], PS[:, sk.goal_sites]])
            return (
                X,
                origins,
                W,
                float(np.dot(w, np.sum((X[:, sk.n_joints :] - targets) ** 2, axis=0))),
            )

        X, origins, W, f = state(q)
        best_q, best_f, stale = q.copy(), f, 0
        recorder.record(q, f)
        while loop.next(best_f, best_q):
            B = self._backward(X, targets, sk, wp)
            q = self._forward_fit(q, X, origins, W, B, sk, wp, axes, lo, hi, int(st["fit_cycles"]))
            X, origins, W, f = state(q)
            recorder.record(q, f, best=min(f, best_f))
            if f < best_f * (1 - st["ftol"]):
                stale = 0
            else:
                stale += 1
            if f < best_f:
                best_q, best_f = q.copy(), f
            if stale >= st["patience"]:
                loop.stop(Status.LOCAL_MINIMUM, f"no improvement in {st['patience']} iterations")
                break
        return loop.result(
            best_q, n_f=loop.it + 1, n_grad=0, message=f"{loop.reason} after {loop.it} iterations"
        )

    @staticmethod
    def _backward(X: np.ndarray, targets: np.ndarray, sk: _Skeleton, wp: np.ndarray) -> np.ndarray:
        """FABRIK's backward pass on points X (3, N): leaves on the targets, sub-bases at the
        weighted centroid of their branches' candidates."""
        par = sk.parent
        L = np.zeros(X.shape[1])
        L[sk.has_parent] = np.linalg.norm(X[:, sk.has_parent] - X[:, par[sk.has_parent]], axis=0)
        B = X.copy()
        B[:, sk.n_joints :] = targets
        for i in reversed(range(sk.n_joints)):
            kids = sk.children[i]
            if kids.size == 0:
                continue
            D = X[:, [i]] - B[:, kids]
            norm = np.linalg.norm(D, axis=0)
            cand = B[:, kids] + D * (L[kids] / np.where(norm > 1e-15, norm, np.inf))
            wk = wp[kids]
            B[:, i] = cand @ wk / wk.sum() if wk.sum() > 0 else cand.mean(axis=1)
        return B

    @staticmethod
    def _forward_fit(
        q, X, origins, W, B, sk: _Skeleton, wp, axes, lo, hi, cycles: int
    ) -> np.ndarray:
        """The forward pass in joint space (see the module): root out, each joint turns its axes to
        bring its subtree's points (as moved by its ancestors) toward B.  The motion so far is
        carried as one rigid transform x ↦ R x + t per joint point.  A ball joint turns about the
        three axes of its parent-fixed frame (unclamped; the box is applied after), which its own
        turns do not move."""
        revolute, ball = axes.revolute, axes.ball
        q = q.copy()
        n_pts = sk.n_joints
        Rs, ts = [None] * n_pts, [None] * n_pts
        for i in range(n_pts):
            par = sk.parent[i]
            R, t = (np.eye(3), np.zeros(3)) if par < 0 else (Rs[par], ts[par])
            sub, dofs = sk.subtree[i], sk.dofs[i]
            if len(dofs) and sub.size:
                A = R @ X[:, sub] + t[:, None]
                target, wk = B[:, sub], wp[sub]
                R_entry = R
                for _ in range(cycles if len(dofs) > 1 else 1):
                    for k in dofs:
                        n = (R_entry if ball[k] else R) @ W[:, k]
                        if revolute[k]:
                            o = R @ origins[:, k] + t
                            phi = best_turn(A - o[:, None], target - o[:, None], wk, n)
                            if not ball[k]:
                                phi = clamp_turn(phi, lo[k] - q[k], hi[k] - q[k])
                            if phi == 0.0:
                                continue
                            M = axis_angle_matrix(n, phi)
                            R, t = M @ R, M @ (t - o) + o
                            A = M @ (A - o[:, None]) + o[:, None]
                        else:
                            step = float(np.dot(wk, n @ (target - A))) / max(
                                float(wk.sum()), 1e-300
                            )
                            phi = float(np.clip(step, lo[k] - q[k], hi[k] - q[k]))
                            t = t + phi * n
                            A = A + phi * n[:, None]
                        axes.turn(q, k, phi)
            Rs[i], ts[i] = R, t
        return np.clip(q, lo, hi)
