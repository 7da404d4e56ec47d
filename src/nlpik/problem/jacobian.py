"""The Jacobian of the stacked soft residual from the FK's joint axes: O(n) per site.

Differentiating the residual through the whole FK graph by AD costs about one FK per residual row
(nine rows for a pose goal), and on a long chain that is most of a fast-path iteration.  The
kinematics give the same derivative for the price of one FK: a revolute coordinate k turns every
frame its joint carries about the world axis w_k through o_k, so for a site frame (R, p) it
carries

    ∂p/∂θ_k = w_k × (p − o_k),        ∂R[:, i]/∂θ_k = w_k × R[:, i],

and a prismatic one slides it, ∂p/∂θ_k = w_k, ∂R/∂θ_k = 0
(:attr:`~nlpik.kinematics.fk.Frames.coords`).
A goal's residual h is a small function of its site's frame and the goal's parameters (and,
for a posture goal, of θ itself), so

    J[:, k] = ∂h/∂θ + Σ_sites (∂h/∂p · ∂p/∂θ_k + Σ_i ∂h/∂R[:, i] · ∂R[:, i]/∂θ_k),

where ∂h/∂(p, R) is taken by AD of h with the site frames as free symbols — a few rows on a few
numbers — and a site contributes only to the columns of the coordinates that carry it (the
tree's sparsity).  Figures with ball or mimic joints keep the AD Jacobian (a rotation vector
has no fixed axis; a mimic coordinate moves several joints).

When every goal reads one site and nothing else, J factors as T K: K (6 × n) stacks the site's
motion per coordinate, (∂p/∂θ_k; w_k) — zero in the columns of the coordinates that do not carry
it — and T = [∂h/∂p, −Σ_i ∂h/∂R[:, i] [R[:, i]]×] (m × 6), since w × R[:, i] = −[R[:, i]]× w.
A long chain with a pose goal has m = 9 rows but only six motions per coordinate, so products
with J cost a third less through the factors and J Jᵀ = T (K Kᵀ) Tᵀ half
(:func:`residual_factors`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from nlpik.goals.base import GoalContext
from nlpik.problem.problem import Problem


def geometric(problem: Problem) -> bool:
    """Whether :func:`residual_jacobian` takes the joint-axis route for ``problem``."""
    fig = problem.figure
    return not fig.mimics and all(j.type != "ball" for j in fig.joints)


@dataclass
class _Terms:
    """The goals' residual h with free symbols for the site frames, and what the FK says."""

    h: ca.SX
    pieces: list  # each soft goal's rows of h, in order
    site_sym: dict  # site -> (R, p) symbols
    frame_vals: dict  # site -> (R, p) in problem.x
    W: ca.SX  # (3, n) axes (revolute) or directions (prismatic)
    origin: ca.SX  # (3, n) the points revolute axes pass through
    direct: ca.SX  # ∂h/∂θ with the site frames held (posture goals)

    def substitute(self, exprs: list[ca.SX]) -> list[ca.SX]:
        """``exprs`` with the site symbols replaced by the FK's frames."""
        frm, to = [], []
        for s, (Rs, ps) in self.site_sym.items():
            Rv, pv = self.frame_vals[s]
            frm += [ca.vec(Rs), ps]
            to += [ca.vec(Rv), pv]
        return ca.substitute(exprs, frm, to)


def _terms(problem: Problem) -> _Terms:
    x, p = problem.x, problem.p
    frames = problem.kinematics.frames
    site_sym: dict[str, tuple[ca.SX, ca.SX]] = {}

    def frame_of(site: str):
        if site not in site_sym:
            site_sym[site] = (ca.SX.sym(f"R_{site}", 3, 3), ca.SX.sym(f"p_{site}", 3, 1))
        return site_sym[site]

    ctx = GoalContext(frame_of, x, problem.kinematics)
    pieces = [
        ca.sqrt(p[b.p_slice.start]) * b.goal.residual(ctx, p[b.p_slice.start + 1 : b.p_slice.stop])
        for b in problem.blocks
        if not b.hard
    ]
    h = ca.vertcat(*pieces)
    # what the kinematics say, as a Function of the kinematics' own symbol, called on x
    names = list(site_sym)
    outs = [e for s in names for e in frames.sites[s]]
    ws = [w if w is not None else ca.SX.zeros(3, 1) for _, w, _ in frames.coords]
    os_ = [o if o is not None else ca.SX.zeros(3, 1) for _, _, o in frames.coords]
    fk = ca.Function("fk_axes", [problem.kinematics.q], [*outs, ca.horzcat(*ws), ca.horzcat(*os_)])
    vals = fk(x)
    frame_vals = {s: (vals[2 * i], vals[2 * i + 1]) for i, s in enumerate(names)}
    return _Terms(h, pieces, site_sym, frame_vals, vals[-2], vals[-1], ca.jacobian(h, x))


def _shared_terms(problem: Problem) -> _Terms:
    """:func:`_terms`, built once per problem (both routes above start from it)."""
    return problem.cache.prepared(("jacobian_terms",), lambda: _terms(problem))


def _carried(problem: Problem, site: str) -> list[int]:
    """The coordinates whose motion carries ``site``."""
    parent = problem.figure.site(site).parent
    return [] if parent is None else _carriers(problem.figure)[parent]


def _site_factors(problem: Problem, t: _Terms, site: str) -> tuple[ca.SX, ca.SX]:
    """(T, K) of one site: ∂h/∂θ through that site's frame is T K (the module docstring)."""
    Rs, ps = t.site_sym[site]
    frame = ca.vertcat(ca.vec(Rs), ps)
    rows = []
    for h in t.pieces:  # only the goals that read this site's frame have rows in T
        if not ca.depends_on(h, frame):
            rows.append(ca.SX(h.shape[0], 6))
            continue
        TR = ca.SX(h.shape[0], 3)
        for i in range(3):
            HR = ca.jacobian(h, Rs[:, i])
            if HR.nnz():
                TR = TR - ca.mtimes(HR, ca.skew(Rs[:, i]))
        rows.append(ca.horzcat(ca.jacobian(h, ps), TR))
    T = ca.vertcat(*rows)
    kinds = [c[0] for c in problem.kinematics.frames.coords]
    cols = [ca.SX(6, 1) for _ in range(problem.dof)]
    for k in _carried(problem, site):
        w = t.W[:, k]
        if kinds[k] == "revolute":
            cols[k] = ca.vertcat(ca.cross(w, ps - t.origin[:, k]), w)
        else:  # prismatic
            cols[k] = ca.vertcat(w, ca.SX(3, 1))
    return T, ca.horzcat(*cols)


def residual_jacobian(problem: Problem) -> tuple[ca.SX, ca.SX]:
    """(r, ∂r/∂θ) of ``problem``'s stacked soft residual, as SX in ``problem.x`` and ``problem.p``.

    r is the residual the problem was built with (√wᵢ rᵢ stacked over the soft goals); the
    Jacobian comes from the joint axes where :func:`geometric` says so (∂h/∂θ + Σ_sites T K),
    else from AD.
    """
    x, r = problem.x, problem.residual
    if not geometric(problem) or r.shape[0] == 0:
        return r, ca.jacobian(r, x)
    t = _shared_terms(problem)
    J = t.direct
    for site in t.site_sym:
        T, K = _site_factors(problem, t, site)
        J = J + ca.mtimes(T, K)
    r_out, J_out = t.substitute([t.h, J])
    return r_out, J_out


def residual_factors(problem: Problem) -> tuple[ca.SX, ca.SX, ca.SX] | None:
    """(r, T, K) with ∂r/∂θ = T K (see the module docstring), as SX in ``problem.x`` and
    ``problem.p``; None unless the figure is :func:`geometric` and every goal reads the same
    one site and nothing else (no posture goal)."""
    if not geometric(problem) or problem.residual.shape[0] == 0:
        return None
    t = _shared_terms(problem)
    if len(t.site_sym) != 1 or t.direct.nnz() > 0:
        return None
    (site,) = t.site_sym
    T, K = _site_factors(problem, t, site)
    r_out, T_out, K_out = t.substitute([t.h, T, K])
    return r_out, T_out, K_out


def _carriers(fig) -> dict[str, list[int]]:
    """For every joint (link) name, the coordinates whose motion carries that link: its own and
    those of every joint above it."""
    out: dict[str, list[int]] = {}
    for j in fig.joints:  # parents come first
        above = out[j.parent] if j.parent is not None else []
        sl = fig.dof_slice(j.name)
        out[j.name] = [*above, *range(sl.start, sl.stop)]
    return out
