"""The few operations the geometry needs, for CasADi symbols and for numpy arrays alike.

The distance formulas of :mod:`nlpik.collision.distance` (and the support polygon's) are written
once against an ``Ops`` object, so the NLP's constraint (CasADi SX, differentiated by AD) and the
judge's recomputation (numpy, batched over any leading axes) are the same formula.  Points are
CasADi 3×1 columns or numpy arrays ``(..., 3)``; scalars are SX or ``(...)`` arrays.  Every
branch is a ``where`` with both sides finite (safe substitutes for divisions), so no NaN can leak
from an unused side into a derivative.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


class NumpyOps:
    """numpy arrays, points along the last axis."""

    @staticmethod
    def dot(a, b):
        """Σ a_i b_i over the last axis."""
        return np.sum(a * b, axis=-1)

    @staticmethod
    def scale(s, v):
        """S · v for a scalar (array) s and points v."""
        return np.asarray(s)[..., None] * v

    where = staticmethod(np.where)
    minimum = staticmethod(np.minimum)
    maximum = staticmethod(np.maximum)
    sqrt = staticmethod(np.sqrt)
    abs = staticmethod(np.abs)

    @staticmethod
    def clip(x, lo, hi):
        """X limited to [lo, hi]."""
        return np.minimum(np.maximum(x, lo), hi)

    @staticmethod
    def cross(a, b):
        """A × b."""
        return np.cross(a, b)

    @staticmethod
    def component(v, i: int):
        """The i-th coordinate of points v."""
        return v[..., i]

    @staticmethod
    def stack(parts):
        """Points from three coordinate arrays."""
        return np.stack(parts, axis=-1)

    logic_and = staticmethod(np.logical_and)

    @staticmethod
    def matvec(M, v):
        """M v for 3×3 matrices M (``(..., 3, 3)``) and points v."""
        return np.einsum("...ij,...j->...i", M, v)

    @staticmethod
    def transpose(M):
        """Mᵀ of 3×3 matrices ``(..., 3, 3)``."""
        return np.swapaxes(M, -1, -2)


class CasadiOps:
    """CasADi SX/MX: points are 3×1 columns."""

    @staticmethod
    def dot(a, b):
        """A · b."""
        return ca.dot(a, b)

    @staticmethod
    def scale(s, v):
        """S · v."""
        return s * v

    where = staticmethod(ca.if_else)
    minimum = staticmethod(ca.fmin)
    maximum = staticmethod(ca.fmax)
    sqrt = staticmethod(ca.sqrt)
    abs = staticmethod(ca.fabs)

    @staticmethod
    def clip(x, lo, hi):
        """X limited to [lo, hi]."""
        return ca.fmin(ca.fmax(x, lo), hi)

    @staticmethod
    def cross(a, b):
        """A × b."""
        return ca.cross(a, b)

    @staticmethod
    def component(v, i: int):
        """The i-th coordinate of v."""
        return v[i]

    @staticmethod
    def stack(parts):
        """A 3×1 column from three scalars."""
        return ca.vertcat(*parts)

    logic_and = staticmethod(ca.logic_and)

    @staticmethod
    def matvec(M, v):
        """M v."""
        return ca.mtimes(M, v)

    @staticmethod
    def transpose(M):
        """Mᵀ."""
        return M.T


NUMPY = NumpyOps()
CASADI = CasadiOps()


def ops_for(x) -> NumpyOps | CasadiOps:
    """The ops that fit ``x``: CasADi for SX/MX/DM, numpy otherwise."""
    return CASADI if isinstance(x, (ca.SX, ca.MX, ca.DM)) else NUMPY
