"""One Levenberg–Marquardt step with the joint limits as an active set, in CasADi symbols.

The step works on the stacked soft residual and is written in symbols so that the whole
iteration compiles to C.

With r(θ) the stacked residual (f = |r|²), J = ∂r/∂θ and g = Jᵀr, one step from θ within the
limits [l, u]:

1. **Active set.** A coordinate is held when it sits on a limit and the gradient pushes it out:
   θᵢ ≤ lᵢ with gᵢ > 0, or θᵢ ≥ uᵢ with gᵢ < 0.  Every other coordinate is free — a coordinate on
   a limit whose gradient points inward is *released* and moves off it.
2. **Damped step on the free set.** d = −(J_Fᵀ J_F + μI)⁻¹ J_Fᵀ r over the free columns J_F
   (through the smaller of the two normal systems: −J_Fᵀ(J_F J_Fᵀ + μI)⁻¹ r when rows < columns),
   held coordinates fixed; ‖d‖∞ capped at ``max_step``.  The damping is μ = λ f, proportional
   to the residual (Yamashita & Fukushima's choice): strong far from the goals, where the linear
   model is poor and a bold step runs into a limit, and vanishing at them, where the step
   becomes Gauss–Newton's and converges quadratically.
3. **Projection with re-solve.** Free coordinates the step would carry past a limit stop on it
   (their displacement fixed at the limit), and the step of the remaining free coordinates is
   solved again for the residual r + J_B d_B those displacements leave (``passes`` − 1 times):
   the step is the subspace minimiser on the new face, not the clipped full step.
4. **Accept or reject.** The trial point is taken if it lowers f; then λ ← max(λ/``down``,
   ``lam_min``), else λ ← λ·``up``.  λ itself is relative (μ = λ f: units 1/rad²).

The state the compiled loop carries is one vector (see :class:`Layout`): θ, r(θ), J(θ), λ, the
certificate's verdict at θ (:mod:`nlpik.goals.verdict`), a status (0 running, 1 goals met by
the certificate, 2 stalled: λ beyond ``lam_max`` or a step below ``xtol``, 3 the certificate
cannot tell — the caller asks the judge, 4 stationary: the projected gradient at θ below ``tol``,
see :func:`stationary`; θ then stays where it is) and the iteration count.  The settings are
inputs, not constants, so one compiled artefact serves every setting.

J is kept as its structural nonzeros, or — for a long chain whose goals read one site — as the
factors T (m × 6) and K (6 × n) of J = T K (:func:`~nlpik.problem.jacobian.residual_factors`),
when rows < columns: then J_F J_Fᵀ = T (K_F K_Fᵀ) Tᵀ takes 21 sums over the columns instead of
m(m + 1)/2, and every product with J goes through six rows instead of m (:class:`Jac`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from nlpik.goals.verdict import MET as PROVED
from nlpik.goals.verdict import UNDECIDED, UNMET
from nlpik.problem import Problem
from nlpik.problem.jacobian import residual_factors, residual_jacobian
from nlpik.solvers.fastpath.certificate import MEASURES, certificate_function

#: The numeric settings the compiled functions take, in this order.
OPTIONS: tuple[str, ...] = (
    "lam0",
    "lam_up",
    "lam_down",
    "lam_min",
    "lam_max",
    "max_step",
    "xtol",
    "tol",
)

RUNNING, MET, STALLED, JUDGE, STATIONARY = 0, 1, 2, 3, 4


@dataclass(frozen=True)
class Layout:
    """Where things sit in the state vector X and the parameter vector P.

    X = [θ (n), r (m), the nonzeros of J's parts (column-major, each of ``parts`` in turn), λ,
    verdict, status, iterations]; P = [p (n_p), lower (n), upper (n), tolerances (4,
    :data:`MEASURES`), options (:data:`OPTIONS`), judge (1: an undecided verdict stops the loop
    with status JUDGE; 0: it runs on)].  ``parts`` is (J,) or (T, K), by sparsity.
    """

    n: int
    m: int
    n_p: int
    parts: tuple[ca.Sparsity, ...]

    @property
    def nnz(self) -> int:
        """Structural nonzeros of J's parts."""
        return sum(int(sp.nnz()) for sp in self.parts)

    @property
    def n_x(self) -> int:
        """Length of X."""
        return self.n + self.m + self.nnz + 4

    @property
    def n_par(self) -> int:
        """Length of P."""
        return self.n_p + 2 * self.n + len(MEASURES) + len(OPTIONS) + 1

    def split_x(self, X: ca.SX | ca.MX):
        """(θ, r, :class:`Jac`, λ, verdict, status, iterations) of a symbolic X (SX or MX)."""
        n, m = self.n, self.m
        k = n + m
        mats = []
        for sp in self.parts:
            mats.append(type(X)(sp, X[k : k + sp.nnz()]))
            k += sp.nnz()
        return X[0:n], X[n : n + m], Jac(*mats), X[k], X[k + 1], X[k + 2], X[k + 3]

    @property
    def status_index(self) -> int:
        """Index of the status entry of X."""
        return self.n + self.m + self.nnz + 2

    def split_p(self, P):
        """(p, lower, upper, tolerances, options, judge) of P."""
        a = self.n_p
        b = a + self.n
        c = b + self.n
        d = c + len(MEASURES)
        e = d + len(OPTIONS)
        return P[0:a], P[a:b], P[b:c], P[c:d], P[d:e], P[e]


class Jac:
    """J = ∂r/∂θ as itself, or as its factors T (m × 6) and K (6 × n) with J = T K."""

    def __init__(self, *parts: ca.SX) -> None:
        """``Jac(J)`` or ``Jac(T, K)``."""
        self.parts = parts
        self.factored = len(parts) == 2
        self.shape = (parts[0].shape[0], parts[-1].shape[1])

    def nz(self) -> ca.SX:
        """The nonzeros of every part, one column (their place in X)."""
        return ca.vertcat(*[P.nz[:] for P in self.parts])

    def tmul(self, v: ca.SX) -> ca.SX:
        """Jᵀ v."""
        if self.factored:
            T, K = self.parts
            return ca.mtimes(K.T, ca.mtimes(T.T, v))
        return ca.mtimes(self.parts[0].T, v)

    def mul(self, d: ca.SX) -> ca.SX:
        """J d."""
        if self.factored:
            T, K = self.parts
            return ca.mtimes(T, ca.mtimes(K, d))
        return ca.mtimes(self.parts[0], d)

    def if_else(self, cond, other: Jac) -> Jac:
        """This J where ``cond``, else ``other`` (same structure)."""
        return Jac(*[ca.if_else(cond, a, b) for a, b in zip(self.parts, other.parts, strict=True)])


def stationary(r, g, held, jn2, tol):
    """1 where θ is a stationary point of f = |r|² on the box [lo, hi], to ``tol``.

    The projected gradient g_F (g = Jᵀr without the coordinates a limit holds, ``held``)
    against the scale of r and J, as MINPACK's ``gtol`` does: max |g_F,j| ≤ tol·|r|·‖J_F‖_F —
    the cosine of the angle between r and J's free columns, dimensionless.  ``jn2`` = ‖J_F‖²_F
    comes from the damped step's normal matrix (:func:`damped_step`): summing J's nonzeros
    again here cost as much as the rest of a chain-100 iteration.
    """
    gf2 = ca.mmax((g * (1 - held)) ** 2)
    return gf2 <= tol**2 * ca.sumsqr(r) * jn2


def layout(problem: Problem, parts: tuple[ca.Sparsity, ...]) -> Layout:
    """The :class:`Layout` of ``problem``'s compiled loop, J in parts of sparsities ``parts``."""
    return Layout(problem.dof, int(problem.residual.shape[0]), int(problem.p.shape[0]), parts)


def _dot(pairs) -> ca.SX:
    """Σ a·b over the pairs, leaving out products with a structural or constant zero."""
    out = ca.SX(0)
    for a, b in pairs:
        if not (a.is_zero() or b.is_zero()):
            out = out + a * b
    return out


def gram(M: ca.SX) -> list[list[ca.SX]]:
    """The lower triangle of M Mᵀ as nested lists (entry [i][j] for j ≤ i).

    It is formed from sparse rows: only products of structural nonzeros (a tree's Jacobian is
    sparse).
    """
    rows = [M[i, :] for i in range(M.shape[0])]
    return [[ca.mtimes(rows[i], rows[j].T) for j in range(i + 1)] for i in range(len(rows))]


def cholesky_solve(A: list[list[ca.SX]], b: ca.SX) -> ca.SX:
    """Solve A x = b for a symmetric positive definite A given by its lower triangle (k×k).

    By an unrolled Cholesky factorisation A = L Lᵀ and two triangular solves (k³/6 multiply-adds
    at most; structural zeros of A and of L are skipped).
    """
    k = len(A)
    L = [[ca.SX(0)] * k for _ in range(k)]
    for j in range(k):
        L[j][j] = ca.sqrt(A[j][j] - _dot((L[j][t], L[j][t]) for t in range(j)))
        inv = 1 / L[j][j]
        for i in range(j + 1, k):
            s = A[i][j] - _dot((L[i][t], L[j][t]) for t in range(j))
            L[i][j] = ca.SX(0) if s.is_zero() else s * inv
    y = [None] * k
    for i in range(k):
        y[i] = (b[i] - _dot((L[i][t], y[t]) for t in range(i))) / L[i][i]
    x = [None] * k
    for i in reversed(range(k)):
        x[i] = (y[i] - _dot((L[t][i], x[t]) for t in range(i + 1, k))) / L[i][i]
    return ca.vertcat(*x)


def damped_step(J: Jac | ca.SX, r: ca.SX, free: ca.SX, lam: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(d, ‖J_F‖²_F): the damped step −(J_Fᵀ J_F + λI)⁻¹ J_Fᵀ r over the columns where ``free``
    is 1, and the squared Frobenius norm of those columns — the trace of the normal matrix
    before λ, which the step forms anyway (:func:`stationary` scales by it).

    Held columns get 0; J may be sparse or factored (:class:`Jac`), and the smaller normal
    system is solved.
    """
    if not isinstance(J, Jac):
        J = Jac(J)
    m, n = J.shape
    if J.factored:  # J_F J_Fᵀ = T (K_F K_Fᵀ) Tᵀ; the factors are only kept when m < n
        T, K = J.parts
        KF = K * ca.repmat(free.T, K.shape[0], 1)
        low = gram(KF)
        k = len(low)
        G = ca.SX(k, k)
        for i in range(k):
            for j in range(i + 1):
                G[i, j] = low[i][j]
                G[j, i] = low[i][j]
        TG = ca.mtimes(T, G)
        A = [[ca.mtimes(TG[i, :], T[j, :].T) for j in range(i + 1)] for i in range(m)]
        norm = _trace_then_damp(A, lam)
        return -ca.mtimes(KF.T, ca.mtimes(T.T, cholesky_solve(A, r))), norm
    JF = J.parts[0] * ca.repmat(free.T, m, 1)
    if m < n:
        A = gram(JF)
        norm = _trace_then_damp(A, lam)
        return -ca.mtimes(JF.T, cholesky_solve(A, r)), norm
    A = gram(JF.T)
    norm = _trace_then_damp(A, lam)
    return -cholesky_solve(A, ca.mtimes(JF.T, r)), norm


def _trace_then_damp(A: list[list[ca.SX]], lam: ca.SX) -> ca.SX:
    """The trace of the lower-triangle rows ``A``, then λ added to their diagonal (in place)."""
    trace = ca.SX(0)
    for i in range(len(A)):
        trace = trace + A[i][i]
        A[i][i] = A[i][i] + lam
    return trace


def residual_parts(problem: Problem) -> tuple[ca.SX, tuple[ca.SX, ...]]:
    """(r, J's parts) as the fast path keeps them: (J,), or (T, K) where that is cheaper."""
    factors = residual_factors(problem)
    if factors is not None and factors[1].shape[0] < problem.dof:
        r, T, K = factors
        return r, (T, K)
    r, J = residual_jacobian(problem)
    return r, (J,)


def build_step(
    problem: Problem, passes: int = 2, form: str = "sx"
) -> tuple[ca.Function, ca.Function, Layout, int]:
    """The Functions (init, step), the layout and the size of the code to compile.

    ``init(θ₀, P) -> X``: θ₀ clipped into the limits, r and J there, λ₀; ``step(X, P) -> X``:
    one iteration as in the module docstring.  The step is an MX Function calling three pieces:
    the first damped step, a re-solve on the face it hits (run only when some free coordinate
    would cross a limit: a branch in the generated C, not a multiplication by zero), and the trial
    point's accept or reject.

    ``form="sx"`` writes each piece out scalar by scalar (structural zeros skipped; fastest for
    up to a few hundred coordinates); the size is the pieces' CasADi instructions with every
    re-solve run.  ``form="mx"`` keeps the pieces matrix operations — loops in the generated C —
    and calls r and J (:func:`residual_parts`) and the Cholesky solve as functions, each written
    once: the C stays small for a chain of a thousand joints, and the size is those two
    functions' instructions.
    """
    if form not in ("sx", "mx", "vm"):
        raise ValueError(f"form must be 'sx', 'mx' or 'vm'; got {form!r}")
    S = ca.SX if form == "sx" else ca.MX
    x, p_sym = problem.x, problem.p
    res, parts = residual_parts(problem)
    lay = layout(problem, tuple(a.sparsity() for a in parts))
    n = lay.n
    rj = ca.Function("rj", [x, p_sym], [res, *parts])
    P = S.sym("P", lay.n_par)
    p, lo, hi, tol, opt, judge = lay.split_p(P)
    o = dict(zip(OPTIONS, ca.vertsplit(opt), strict=True))
    cert_fn = certificate_function(problem)
    solve_fn = {"sx": None, "mx": _solver_for, "vm": _linsol_for}[form]
    solve_fn = None if solve_fn is None else solve_fn(lay)

    def verdict(r):
        return S(UNMET) if cert_fn is None else cert_fn(r, p, tol)

    def status_of(v, otherwise):
        """MET where the verdict is, JUDGE where it is undecided and the judge is wanted."""
        ask = ca.logic_and(v == UNDECIDED, judge)
        return ca.if_else(v == PROVED, MET, ca.if_else(ask, JUDGE, otherwise))

    def damped(J, r, free, lam):
        if solve_fn is None:
            return damped_step(J, r, free, lam)
        return _damped_step_mx(J, r, free, lam, solve_fn)

    # init
    q0 = S.sym("q0", n)
    qc = ca.fmin(ca.fmax(q0, lo), hi)
    r0, *J0 = rj(qc, p)
    v0 = verdict(r0)
    X0 = ca.vertcat(qc, r0, Jac(*J0).nz(), o["lam0"], v0, status_of(v0, RUNNING), 0)
    init = ca.Function("init", [q0, P], [X0], ["q0", "P"], ["X0"])

    X = S.sym("X", lay.n_x)
    q, r, J, lam, v_now, _, its = lay.split_x(X)

    def capped(d):
        return d * ca.fmin(1, o["max_step"] / ca.fmax(ca.mmax(ca.fabs(d)), 1e-300))

    def crosses(d, free):
        return ca.mmax(free * ca.logic_or(q + d < lo, q + d > hi))

    # 1. active set and the damped step on the free coordinates
    mu = lam * ca.sumsqr(r)  # the damping, proportional to the residual
    g = J.tmul(r)
    held = ca.logic_or(ca.logic_and(q <= lo, g > 0), ca.logic_and(q >= hi, g < 0))
    free = 1 - held
    d, jn2 = damped(J, r, free, mu)
    d = capped(d)
    # stationarity of the point X itself, from the g, active set and normal matrix its step
    # uses (at the trial point it would cost another Jᵀr and ‖J‖ every iteration): a stationary
    # X stays, one iteration on
    still = stationary(r, g, held, jn2, o["tol"])
    first = ca.Function(
        "first",
        [X, P],
        [d, free, crosses(d, free), still],
        ["X", "P"],
        ["d", "free", "c", "still"],
    )
    # 2. free coordinates the step carries past a limit stop on it; the rest is solved again
    d_in, free_in = S.sym("d", n), S.sym("free", n)
    target = q + d_in
    out = free_in * ca.logic_or(target < lo, target > hi)
    d_fixed = out * (ca.fmin(ca.fmax(target, lo), hi) - q)
    d2 = d_fixed + capped(damped(J, r + J.mul(d_fixed), free_in * (1 - out), mu)[0])
    names = (["X", "P", "d", "free"], ["d_next", "c"])
    repass = ca.Function("repass", [X, P, d_in, free_in], [d2, crosses(d2, free_in)], *names)
    keep = ca.Function("keep", [X, P, d_in, free_in], [d_in, S(0)], *names)
    # 3. the trial point, accepted if it lowers f (a stationary X has none: it stays)
    still_in = S.sym("still")
    q_try = ca.fmin(ca.fmax(q + d_in * (1 - still_in), lo), hi)
    r_try, *J_try = rj(q_try, p)
    f, f_try = ca.sumsqr(r), ca.sumsqr(r_try)
    accept = ca.logic_and(f_try < f, 1 - still_in)
    step = ca.mmax(ca.fabs(q_try - q))
    lam_new = ca.if_else(accept, ca.fmax(lam / o["lam_down"], o["lam_min"]), lam * o["lam_up"])
    q_new = ca.if_else(accept, q_try, q)
    r_new = ca.if_else(accept, r_try, r)
    stalled = ca.logic_or(lam_new > o["lam_max"], step < o["xtol"])
    v_try = verdict(r_try)
    v_new = ca.if_else(accept, v_try, v_now)
    J_new = Jac(*J_try).if_else(accept, J).nz()
    going = ca.if_else(still_in, STATIONARY, ca.if_else(stalled, STALLED, RUNNING))
    status = ca.if_else(accept, status_of(v_try, going), going)
    X_new = ca.vertcat(q_new, r_new, J_new, lam_new, v_new, status, its + 1)
    finish = ca.Function(
        "finish", [X, P, d_in, still_in], [X_new], ["X", "P", "d", "still"], ["X_next"]
    )
    # the step: first, (passes − 1) conditional re-solves, finish
    Xm, Pm = ca.MX.sym("X", lay.n_x), ca.MX.sym("P", lay.n_par)
    dm, fm, cm, sm = first(Xm, Pm)
    branch = ca.Function.conditional("resolve", [keep], repass)  # 0: keep the step, else re-solve
    for _ in range(passes - 1):
        dm, cm = branch(cm, Xm, Pm, dm, fm)
    step_fn = ca.Function("step", [Xm, Pm], [finish(Xm, Pm, dm, sm)], ["X", "P"], ["X_next"])
    if form != "sx":
        return init, step_fn, lay, rj.n_instructions() + solve_fn.n_instructions()
    size = first.n_instructions() + (passes - 1) * repass.n_instructions()
    return init, step_fn, lay, size + finish.n_instructions()


def _solver_for(lay: Layout) -> ca.Function:
    """``solve(A, b) = A⁻¹ b`` for the symmetric positive definite normal matrix of the step's
    size (the smaller of rows and columns), by :func:`cholesky_solve` on a dense A."""
    k = min(lay.m, lay.n)
    A, b = ca.SX.sym("A", k, k), ca.SX.sym("b", k)
    low = [[A[i, j] for j in range(i + 1)] for i in range(k)]
    return ca.Function("spd_solve", [A, b], [cholesky_solve(low, b)], ["A", "b"], ["x"])


#: The linear solver plugin of the "vm" form (native code in CasADi: nothing to generate).
VM_LINSOL = "ldl"


def _linsol_for(lay: Layout) -> ca.Function:
    """``solve(A, b) = A⁻¹ b`` by CasADi's own linear solver (:data:`VM_LINSOL`): built in
    microseconds, run natively — the form for the virtual machine."""
    k = min(lay.m, lay.n)
    A, b = ca.MX.sym("A", k, k), ca.MX.sym("b", k)
    return ca.Function("spd_solve", [A, b], [ca.solve(A, b, VM_LINSOL)], ["A", "b"], ["x"])


def _damped_step_mx(J: Jac, r, free, lam, spd_solve: ca.Function):
    """:func:`damped_step` with matrix products (MX), the Cholesky solve a called function."""
    m, n = J.shape
    if J.factored:
        T, K = J.parts
        KF = K * ca.repmat(free.T, K.shape[0], 1)
        N = ca.mtimes(ca.mtimes(T, ca.mtimes(KF, KF.T)), T.T)
        d = -ca.mtimes(KF.T, ca.mtimes(T.T, spd_solve(ca.densify(N + lam * ca.DM.eye(m)), r)))
        return d, ca.trace(N)
    JF = J.parts[0] * ca.repmat(free.T, m, 1)
    if m < n:
        N = ca.mtimes(JF, JF.T)
        return -ca.mtimes(JF.T, spd_solve(ca.densify(N + lam * ca.DM.eye(m)), r)), ca.trace(N)
    N = ca.mtimes(JF.T, JF)
    return -spd_solve(ca.densify(N + lam * ca.DM.eye(n)), ca.mtimes(JF.T, r)), ca.trace(N)
