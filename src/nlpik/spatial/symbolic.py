"""Rotation helpers on CasADi symbols (SX/MX), for forward kinematics and goals.

They use only arithmetic that works for numbers and symbols alike, with no Python ``if`` on
symbolic values.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def axis_angle_matrix_sym(axis: np.ndarray, angle):
    """Rotation matrix about a fixed (numeric) unit axis a by a symbolic angle θ (Rodrigues):
    R = cos θ I + sin θ [a]× + (1 − cos θ) a aᵀ.

    Terms with a zero coefficient are left out, so for axes along x, y or z the entries off the
    elementary rotation are constant zeros (stored as entries; CasADi folds them away).
    """
    a = np.asarray(axis, dtype=float)
    c, s = ca.cos(angle), ca.sin(angle)
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    A = np.outer(a, a)
    rows = []
    for i in range(3):
        row = []
        for j in range(3):
            if i == j:
                term = 1.0 if A[i, i] == 1.0 else c + A[i, i] * (1 - c) if A[i, i] != 0.0 else c
            else:
                term = 0.0
                if K[i, j] != 0.0:
                    term = term + K[i, j] * s
                if A[i, j] != 0.0:
                    term = term + A[i, j] * (1 - c)
            row.append(term)
        rows.append(ca.horzcat(*row))
    return ca.vertcat(*rows)


def quat_to_matrix_sym(q):
    """The seed's rotation matrix M (3×3) of a symbolic unit quaternion q = (s, x, y, z)."""
    s, x, y, z = q[0], q[1], q[2], q[3]
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * x * y - 2 * s * z, 2 * s * y + 2 * x * z),
        ca.horzcat(2 * x * y + 2 * s * z, 1 - 2 * (x * x + z * z), -2 * s * x + 2 * y * z),
        ca.horzcat(-2 * s * y + 2 * x * z, 2 * s * x + 2 * y * z, 1 - 2 * (x * x + y * y)),
    )


#: θ² [rad²] below which :func:`rotvec_matrix_sym` uses the Taylor series of sin θ/θ and
#: (1 − cos θ)/θ² in θ²: five terms leave an error below 1e-17 there, and above it the closed
#: forms and their first two derivatives lose no more than ~1e-13 to cancellation.
ROTVEC_SERIES_BELOW = 1e-2


def rotvec_matrix_sym(v):
    """R = exp([v]×) of a symbolic rotation vector v (3×1), branch-free and smooth at v = 0.

    Rodrigues' formula R = I + a [v]× + b [v]×², [v]×² = v vᵀ − θ² I, with a = sin θ/θ and
    b = (1 − cos θ)/θ², both analytic in t = θ² = v·v: written as their Taylor series below
    :data:`ROTVEC_SERIES_BELOW` and in closed form above, where the closed form is evaluated at a
    safe substitute t (never √0), so the value, gradient and Hessian are finite everywhere (the
    ``where`` trick, with ``casadi.if_else``).
    """
    t = ca.sumsqr(v)
    small = t < ROTVEC_SERIES_BELOW
    safe = ca.if_else(small, ROTVEC_SERIES_BELOW, t)
    theta = ca.sqrt(safe)
    x = -t
    # a = Σ (−t)^k / (2k + 1)!,   b = Σ (−t)^k / (2k + 2)!
    a_series = 1 + x * (1 / 6 + x * (1 / 120 + x * (1 / 5040 + x / 362880)))
    b_series = 1 / 2 + x * (1 / 24 + x * (1 / 720 + x * (1 / 40320 + x / 3628800)))
    a = ca.if_else(small, a_series, ca.sin(theta) / theta)
    b = ca.if_else(small, b_series, (1 - ca.cos(theta)) / safe)
    x0, x1, x2 = v[0], v[1], v[2]
    bxy, bxz, byz = b * x0 * x1, b * x0 * x2, b * x1 * x2
    ax, ay, az = a * x0, a * x1, a * x2
    return ca.vertcat(
        ca.horzcat(1 + b * (x0 * x0 - t), bxy - az, bxz + ay),
        ca.horzcat(bxy + az, 1 + b * (x1 * x1 - t), byz - ax),
        ca.horzcat(bxz - ay, byz + ax, 1 + b * (x2 * x2 - t)),
    )
