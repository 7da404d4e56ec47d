"""Verdicts on a goal's residual rows: the pieces a goal kind's certificate is made of.

The compiled fast path sees only the stacked soft residual r = (√w₁ r₁, √w₂ r₂, ...).  Each
goal kind turns its own rows into a *verdict* (:meth:`~nlpik.goals.base.Goal.certificate`), an
SX expression worth

- :data:`MET` (1): every error measure the goal reports (:meth:`~nlpik.goals.base.Goal.errors`)
  is within its tolerance — the judge of :func:`nlpik.solvers.solve` accepts it;
- :data:`UNMET` (0): some measure is beyond its tolerance — the judge rejects it;
- :data:`UNDECIDED` (2): the rows cannot tell — a weight or a scale of 0 (the rows are zero
  whatever the error), or a value within the relative band :data:`BAND` of its bound, where
  round-off between the compiled residual and the judge's numpy measures could tip it.  The
  fast path then asks the judge itself.

So a certificate is exact: it agrees with the judge wherever it decides.  :func:`within` is the
test of one squared quantity against its squared bound, :func:`distance` that test for a measure
that is the norm of the goal's residual, :func:`combine` the verdict of several,
:func:`chord` the chord length of an angle (aim and orientation measures are angles, their rows
chords).
"""

from __future__ import annotations

import math

import casadi as ca

#: The verdicts.
UNMET, MET, UNDECIDED = 0, 1, 2
#: Relative band around a squared bound in which no verdict is given (round-off).
BAND = 1e-6


def within(sq, bound):
    """The verdict on ``sq ≤ bound`` (both squared, ≥ 0): MET below ``bound·(1 − BAND)`` when
    ``bound`` > 0, UNMET above ``bound·(1 + BAND)``, UNDECIDED between (and where ``bound`` is 0
    or NaN: a weight of 0 makes the rows and the bound 0)."""
    met = ca.logic_and(bound > 0, sq <= bound * (1 - BAND))
    unmet = sq > bound * (1 + BAND)
    return ca.if_else(met, MET, ca.if_else(unmet, UNMET, UNDECIDED))


def distance(r, w, tau):
    """The verdict on a distance measure that is the norm of the goal's own residual: the rows
    ``r`` = √w·residual against ``tau`` [m] (position, line, plane, box, half-space)."""
    return within(ca.sumsqr(r), w * tau**2)


def combine(verdicts):
    """One verdict for several: UNMET if any is, else MET if all are, else UNDECIDED."""
    verdicts = list(verdicts)
    if not verdicts:
        return ca.SX(MET)
    any_unmet = ca.SX(0)
    all_met = ca.SX(1)
    for v in verdicts:
        any_unmet = ca.logic_or(any_unmet, v == UNMET)
        all_met = ca.logic_and(all_met, v == MET)
    return ca.if_else(any_unmet, UNMET, ca.if_else(all_met, MET, UNDECIDED))


def chord(angle):
    """2 sin(min(angle, π)/2): the distance between two unit vectors ``angle`` [rad] apart (an
    error angle is at most π, so a tolerance of π or more admits every angle)."""
    return 2 * ca.sin(ca.fmin(angle, math.pi) / 2)
