"""Central finite differences: the independent reference for gradients and Jacobians in the
tests."""

from __future__ import annotations

import numpy as np


def central_gradient(f, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """∇f by central differences of a scalar function."""
    g = np.zeros(x.size)
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = h
        g[i] = (f(x + e) - f(x - e)) / (2 * h)
    return g


def central_jacobian(f, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """∂f/∂x (rows: outputs) by central differences of a vector function."""
    cols = []
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = h
        cols.append(
            (np.asarray(f(x + e), dtype=float).ravel() - np.asarray(f(x - e), dtype=float).ravel())
            / (2 * h)
        )
    return np.column_stack(cols)
