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
"""

from __future__ import annotations

import casadi as ca

from nlpik.goals.base import GoalContext
from nlpik.problem.problem import Problem


def geometric(problem: Problem) -> bool:
    """Whether :func:`residual_jacobian` takes the joint-axis route for ``problem``."""
    fig = problem.figure
    return not fig.mimics and all(j.type != "ball" for j in fig.joints)


def residual_jacobian(problem: Problem) -> tuple[ca.SX, ca.SX]:
    """(r, ∂r/∂θ) of ``problem``'s stacked soft residual, as SX in ``problem.x`` and ``problem.p``.

    r is the residual the problem was built with (√wᵢ rᵢ stacked over the soft goals); the
    Jacobian comes from the joint axes where :func:`geometric` says so, else from AD.
    """
    x, r = problem.x, problem.residual
    if not geometric(problem) or r.shape[0] == 0:
        return r, ca.jacobian(r, x)
    fig = problem.figure
    kin = problem.kinematics
    frames = kin.frames
    # the goals' residuals with free symbols for the site frames they read
    site_sym: dict[str, tuple[ca.SX, ca.SX]] = {}

    def frame_of(site: str):
        if site not in site_sym:
            site_sym[site] = (ca.SX.sym(f"R_{site}", 3, 3), ca.SX.sym(f"p_{site}", 3, 1))
        return site_sym[site]

    ctx = GoalContext(frame_of, x)
    p = problem.p
    h = ca.vertcat(
        *[
            ca.sqrt(p[b.p_slice.start])
            * b.goal.residual(ctx, p[b.p_slice.start + 1 : b.p_slice.stop])
            for b in problem.blocks
            if not b.hard
        ]
    )
    m = h.shape[0]
    # what the kinematics say, as a Function of the kinematics' own symbol
    names = list(site_sym)
    outs = []
    for s in names:
        R, pos = frames.sites[s]
        outs += [R, pos]
    ws = [w if w is not None else ca.SX.zeros(3, 1) for _, w, _ in frames.coords]
    os_ = [o if o is not None else ca.SX.zeros(3, 1) for _, _, o in frames.coords]
    fk = ca.Function("fk_axes", [kin.q], [*outs, ca.horzcat(*ws), ca.horzcat(*os_)])
    vals = fk(x)
    W, origin = vals[-2], vals[-1]
    frame_vals = {s: (vals[2 * i], vals[2 * i + 1]) for i, s in enumerate(names)}
    # ∂h/∂θ directly (posture goals), and ∂h/∂(p, R columns) of every site
    direct = ca.jacobian(h, x)
    carriers = _carriers(fig)
    cols = [direct[:, k] for k in range(fig.dof)]
    subst_from, subst_to = [], []
    for s in names:
        Rs, ps = site_sym[s]
        Rv, pv = frame_vals[s]
        subst_from += [ca.vec(Rs), ps]
        subst_to += [ca.vec(Rv), pv]
        Hp = ca.jacobian(h, ps)
        HR = [ca.jacobian(h, Rs[:, i]) for i in range(3)]
        used_R = [i for i in range(3) if HR[i].nnz() > 0]
        for k in carriers[fig.site(s).parent] if fig.site(s).parent is not None else ():
            kind = frames.coords[k][0]
            w = W[:, k]
            if kind == "revolute":
                col = ca.mtimes(Hp, ca.cross(w, ps - origin[:, k])) if Hp.nnz() else ca.SX(m, 1)
                for i in used_R:
                    col = col + ca.mtimes(HR[i], ca.cross(w, Rs[:, i]))
            else:  # prismatic
                col = ca.mtimes(Hp, w) if Hp.nnz() else ca.SX(m, 1)
            cols[k] = cols[k] + col
    J = ca.horzcat(*cols)
    r_out, J_out = ca.substitute([h, J], subst_from, subst_to)
    return r_out, J_out


def _carriers(fig) -> dict[str, list[int]]:
    """For every joint (link) name, the coordinates whose motion carries that link: its own and
    those of every joint above it."""
    out: dict[str, list[int]] = {}
    for j in fig.joints:  # parents come first
        above = out[j.parent] if j.parent is not None else []
        sl = fig.dof_slice(j.name)
        out[j.name] = [*above, *range(sl.start, sl.stop)]
    return out
