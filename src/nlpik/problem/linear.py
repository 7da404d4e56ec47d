"""Linear constraints on the joint vector: lb ≤ A θ ≤ ub (equalities where lb = ub).

Zhao & Badler allow general linear constraints on θ beside the joint limits, for example
vertebrae of one spine group sharing a rotation.  Rows can be written by coordinate name.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nlpik.errors import ProblemError, unknown
from nlpik.figure.figure import Figure


@dataclass(frozen=True)
class LinearConstraints:
    """``lb ≤ A θ ≤ ub``; ``A`` is (m, dof), ``names`` label the rows in messages."""

    A: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        A = np.atleast_2d(np.asarray(self.A, dtype=float))
        m = A.shape[0]
        lb = np.broadcast_to(np.asarray(self.lb, dtype=float), (m,)).copy()
        ub = np.broadcast_to(np.asarray(self.ub, dtype=float), (m,)).copy()
        if not np.all(np.isfinite(A)):
            raise ProblemError("linear constraints: A must be finite")
        if np.any(np.isnan(lb)) or np.any(np.isnan(ub)):
            raise ProblemError("linear constraints: lb and ub must not be NaN")
        names = tuple(self.names) or tuple(f"row {i}" for i in range(m))
        if len(names) != m:
            raise ProblemError(f"linear constraints: {len(names)} names for {m} rows")
        bad = np.flatnonzero(lb > ub)
        if bad.size:
            raise ProblemError(f"linear constraints: lb > ub in {[names[i] for i in bad]}")
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "lb", lb)
        object.__setattr__(self, "ub", ub)
        object.__setattr__(self, "names", names)

    @property
    def m(self) -> int:
        """Number of rows."""
        return self.A.shape[0]

    @staticmethod
    def from_rows(figure: Figure, rows: list[dict]) -> LinearConstraints:
        """Rows by coordinate name:
        ``{"coeffs": {"lower_lumbar[0]": 1, "upper_lumbar[0]": -1}, "lb": 0, "ub": 0}``.

        Give ``"eq"`` instead of lb/ub for an equality; a missing bound is unbounded.
        """
        A = np.zeros((len(rows), figure.dof))
        lb, ub, names = np.full(len(rows), -np.inf), np.full(len(rows), np.inf), []
        for i, row in enumerate(rows):
            if not isinstance(row, dict):
                raise ProblemError(
                    f"linear constraint row {i}: must be a table; got {type(row).__name__}"
                )
            extra = sorted(set(row) - {"coeffs", "lb", "ub", "eq", "name"})
            if extra:
                raise ProblemError(
                    f"linear constraint row {i}: unknown key(s) {extra}; valid: "
                    "'coeffs', 'lb', 'ub', 'eq', 'name'"
                )
            if "eq" in row and ("lb" in row or "ub" in row):
                raise ProblemError(f"linear constraint row {i}: give 'eq' or 'lb'/'ub', not both")
            for name, c in row.get("coeffs", {}).items():
                if name not in figure.dof_index:
                    raise ProblemError(
                        f"linear constraint row {i}: "
                        f"{unknown('coordinate', name, figure.dof_names)}"
                    )
                try:
                    A[i, figure.dof_index[name]] = float(c)
                except (TypeError, ValueError):
                    raise ProblemError(
                        f"linear constraint row {i}: coefficient of {name!r} must be a number; "
                        f"got {c!r}"
                    ) from None
            try:
                if "eq" in row:
                    lb[i] = ub[i] = float(row["eq"])
                lb[i] = float(row.get("lb", lb[i]))
                ub[i] = float(row.get("ub", ub[i]))
            except (TypeError, ValueError):
                raise ProblemError(
                    f"linear constraint row {i}: bounds must be numbers; got {row!r}"
                ) from None
            names.append(row.get("name", f"row {i}"))
        return LinearConstraints(A, lb, ub, tuple(names))

    @staticmethod
    def equal_coordinates(figure: Figure, groups: list[list[str]]) -> LinearConstraints:
        """θ_a = θ_b for every consecutive pair in each group (e.g. vertebrae sharing one
        rotation)."""
        rows = []
        for group in groups:
            repeated = sorted({c for c in group if list(group).count(c) > 1})
            if repeated:
                raise ProblemError(
                    f"equal_coordinates: group {list(group)} names {repeated} more than once"
                )
            for a, b in zip(group, group[1:], strict=False):  # neighbours
                rows.append({"coeffs": {a: 1.0, b: -1.0}, "eq": 0.0, "name": f"{a} = {b}"})
        return LinearConstraints.from_rows(figure, rows)

    def check_width(self, dof: int) -> None:
        """A must have one column per coordinate."""
        if self.A.shape[1] != dof:
            raise ProblemError(
                f"linear constraints: A has {self.A.shape[1]} columns but the figure has {dof} DoF"
            )

    def violation(self, q: np.ndarray) -> float:
        """Largest amount by which q breaks a row (0 when feasible)."""
        Aq = self.A @ q
        return float(max(0.0, np.max(self.lb - Aq, initial=0.0), np.max(Aq - self.ub, initial=0.0)))

    def check_feasible(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        tol: float = 1e-9,
        *,
        names: tuple[str, ...] | None = None,
    ) -> None:
        """Raise :class:`ProblemError` naming the rows (and joint limits) that cannot hold together.

        Solves the elastic LP  min Σ s  s.t.  lb − s ≤ Aθ ≤ ub + s, lower ≤ θ ≤ upper, s ≥ 0
        (scipy's HiGHS).  A positive optimum proves infeasibility; the rows and limits with non-zero
        multipliers form a conflicting subset (the dual is a Farkas certificate), so every side
        of a conflict is named, not only the row that happened to take the slack.  ``names``
        label the coordinates (default ``θ[i]``).
        """
        from scipy.optimize import linprog

        m, n = self.A.shape
        lo = np.where(np.isfinite(lower), lower, None)
        hi = np.where(np.isfinite(upper), upper, None)
        c = np.concatenate([np.zeros(n), np.ones(m)])
        A_ub, b_ub, row_of = [], [], []
        eye = np.eye(m)
        for i in range(m):
            if np.isfinite(self.ub[i]):
                A_ub.append(np.concatenate([self.A[i], -eye[i]]))
                b_ub.append(self.ub[i])
                row_of.append(i)
            if np.isfinite(self.lb[i]):
                A_ub.append(np.concatenate([-self.A[i], -eye[i]]))
                b_ub.append(-self.lb[i])
                row_of.append(i)
        if not A_ub:
            return
        bounds = list(zip(lo, hi, strict=True)) + [(0, None)] * m
        res = linprog(c, A_ub=np.array(A_ub), b_ub=np.array(b_ub), bounds=bounds, method="highs")
        if res.status != 0:
            raise ProblemError(f"linear constraints: feasibility check failed ({res.message})")
        if res.fun <= tol:
            return
        duals = np.abs(res.ineqlin.marginals)
        rows = sorted(
            {row_of[k] for k in np.flatnonzero(duals > tol)} | set(np.flatnonzero(res.x[n:] > tol))
        )
        coord = names or tuple(f"θ[{j}]" for j in range(n))
        limits = [
            f"{coord[j]} lower" for j in np.flatnonzero(np.abs(res.lower.marginals[:n]) > tol)
        ]
        limits += [
            f"{coord[j]} upper" for j in np.flatnonzero(np.abs(res.upper.marginals[:n]) > tol)
        ]
        raise ProblemError(
            "linear constraints are infeasible within the joint limits (violated by "
            f"{res.fun:.3g} in all); conflicting rows: "
            + ", ".join(self.names[i] for i in rows)
            + (f"; with the joint limits {', '.join(limits)}" if limits else "")
        )
