"""Velocity curves: the distance–time function, normalised.

A curve is σ(τ): the fraction of the path covered at the fraction τ = t / T of the clip's
duration T, with σ(0) = 0 and σ(1) = 1, so the clip covers the path (length L) in its duration:
s(t) = L σ(t / T), speed ds/dt = (L / T) σ'(t / T).  Kinds (Blender's easing vocabulary):

* ``constant`` — σ = τ.
* ``sine`` — ease in-out σ = (1 − cos πτ) / 2; ``ease = "in"``: 1 − cos(πτ/2), ``"out"``: sin(πτ/2).
* ``smoothstep`` — ease in-out σ = 3τ² − 2τ³; ``"in"`` and ``"out"`` are its halves stretched
  (in: 2 f(τ/2), out: 2 f((1 + τ)/2) − 1, which for ``sine`` gives the forms above).
* ``trapezoid`` — constant acceleration for the fraction ``accelerate`` of the time, cruise, then
  constant deceleration for ``decelerate``; the cruise speed is 1 / (1 − (a + d)/2) so σ(1) = 1.
* ``keys`` — user keys (τ, σ) through a monotone cubic (``PchipInterpolator``): τ strictly
  increasing and σ non-decreasing, both within [0, 1]; (0, 0) and (1, 1) are added where the keys
  do not start at τ = 0 or end at τ = 1, and a key at τ = 0 must have σ = 0 (at τ = 1, σ = 1).
  Anything else is an error, not a wobble.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator

from nlpik.errors import MotionError, choices

VELOCITY_KINDS: tuple[str, ...] = ("constant", "sine", "smoothstep", "trapezoid", "keys")
EASES: tuple[str, ...] = ("in-out", "in", "out")


@dataclass(frozen=True)
class VelocityCurve:
    """σ(τ) and σ'(τ) of one kind; build with :func:`velocity_curve`.

    Attributes:
        kind: one of :data:`VELOCITY_KINDS`.
        ease: ``in-out``, ``in`` or ``out`` (sine and smoothstep).
        accelerate, decelerate: time fractions (trapezoid).
        keys: ``((τ, σ), ...)`` including the added ends (keys).
    """

    kind: str = "constant"
    ease: str = "in-out"
    accelerate: float = 0.0
    decelerate: float = 0.0
    keys: tuple[tuple[float, float], ...] = ()

    def fraction(self, tau) -> np.ndarray:
        """σ(τ) for τ of any shape, τ clipped to [0, 1]; exactly 0 at τ = 0 and 1 at τ = 1."""
        tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
        if self.kind == "constant":
            return tau.copy()
        if self.kind in ("sine", "smoothstep"):
            out = self._eased(tau, derivative=False)
        elif self.kind == "trapezoid":
            out = self._trapezoid(tau, derivative=False)
        else:
            out = self._pchip(tau)
        out = np.clip(out, 0.0, 1.0)
        return np.where(tau == 0.0, 0.0, np.where(tau == 1.0, 1.0, out))

    def rate(self, tau) -> np.ndarray:
        """σ'(τ) = dσ/dτ (speed relative to the average speed L / T)."""
        tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
        if self.kind == "constant":
            return np.ones_like(tau)
        if self.kind in ("sine", "smoothstep"):
            return self._eased(tau, derivative=True)
        if self.kind == "trapezoid":
            return self._trapezoid(tau, derivative=True)
        return self._pchip.derivative()(tau)

    # ---- kinds -----------------------------------------------------------------------------
    def _in_out(self, x: np.ndarray, derivative: bool) -> np.ndarray:
        if self.kind == "sine":
            return (
                0.5 * np.pi * np.sin(np.pi * x) if derivative else 0.5 * (1.0 - np.cos(np.pi * x))
            )
        return 6.0 * x * (1.0 - x) if derivative else x * x * (3.0 - 2.0 * x)

    def _eased(self, tau: np.ndarray, derivative: bool) -> np.ndarray:
        if self.ease == "in-out":
            return self._in_out(tau, derivative)
        if self.ease == "in":
            return self._in_out(tau / 2, True) if derivative else 2.0 * self._in_out(tau / 2, False)
        if derivative:
            return self._in_out((1 + tau) / 2, True)
        return 2.0 * self._in_out((1 + tau) / 2, False) - 1.0

    def _trapezoid(self, tau: np.ndarray, derivative: bool) -> np.ndarray:
        a, d = self.accelerate, self.decelerate
        v = 1.0 / (1.0 - 0.5 * (a + d))
        rise = tau < a
        fall = tau > 1.0 - d
        if derivative:
            out = np.full_like(tau, v)
            out = np.where(rise, v * tau / np.where(a > 0, a, 1.0), out)
            return np.where(fall, v * (1.0 - tau) / np.where(d > 0, d, 1.0), out)
        out = v * (0.5 * a + (tau - a))
        out = np.where(rise, v * tau * tau / (2.0 * np.where(a > 0, a, 1.0)), out)
        return np.where(fall, 1.0 - v * (1.0 - tau) ** 2 / (2.0 * np.where(d > 0, d, 1.0)), out)

    @property
    def _pchip(self) -> PchipInterpolator:
        f = self.__dict__.get("_f")
        if f is None:
            k = np.asarray(self.keys, dtype=float)
            f = PchipInterpolator(k[:, 0], k[:, 1])
            object.__setattr__(self, "_f", f)
        return f

    def describe(self) -> str:
        """A short label such as ``sine in-out`` or ``trapezoid 0.2/0.3``."""
        if self.kind in ("sine", "smoothstep"):
            return f"{self.kind} {self.ease}"
        if self.kind == "trapezoid":
            return f"trapezoid {self.accelerate:g}/{self.decelerate:g}"
        if self.kind == "keys":
            return f"keys ({len(self.keys)})"
        return self.kind


def velocity_curve(
    kind: str = "constant",
    ease: str = "in-out",
    accelerate: float = 0.25,
    decelerate: float = 0.25,
    keys=None,
    what: str = "velocity",
) -> VelocityCurve:
    """A checked :class:`VelocityCurve`; ``what`` names it in errors (a config key path).

    Raises:
        MotionError: unknown kind or ease; trapezoid fractions outside [0, 1] or summing above 1;
            keys that are out of range, not increasing in τ, or decreasing in σ.
    """
    if kind not in VELOCITY_KINDS:
        raise MotionError(
            f"{what}.kind: unknown velocity curve {kind!r}; valid: {choices(VELOCITY_KINDS)}"
        )
    if ease not in EASES:
        raise MotionError(f"{what}.ease: unknown ease {ease!r}; valid: {choices(EASES)}")
    if kind == "trapezoid":
        for name, x in (("accelerate", accelerate), ("decelerate", decelerate)):
            if not (np.isfinite(x) and 0.0 <= x <= 1.0):
                raise MotionError(f"{what}.{name}: must be a time fraction in [0, 1]; got {x!r}")
        if accelerate + decelerate > 1.0 + 1e-12:
            raise MotionError(
                f"{what}: accelerate + decelerate = {accelerate + decelerate:g} > 1; "
                "the two phases must fit in the clip (their sum at most 1)"
            )
        return VelocityCurve("trapezoid", ease, float(accelerate), float(decelerate))
    if kind == "keys":
        return VelocityCurve("keys", ease, keys=_keys(keys, what))
    return VelocityCurve(kind, ease)


def _keys(keys, what: str) -> tuple[tuple[float, float], ...]:
    where = f"{what}.keys"
    try:
        k = np.asarray(keys, dtype=float)
    except (TypeError, ValueError):
        raise MotionError(
            f"{where}: must be an array of [t, s] pairs (time and distance fractions); got {keys!r}"
        ) from None
    if k.ndim != 2 or k.shape[1] != 2 or len(k) < 1:
        raise MotionError(
            f"{where}: must be an array of [t, s] pairs (time and distance fractions); "
            f"got shape {k.shape}"
        )
    for i, (t, s) in enumerate(k):
        if not (np.isfinite(t) and 0.0 <= t <= 1.0 and np.isfinite(s) and 0.0 <= s <= 1.0):
            raise MotionError(
                f"{where}[{i}]: [{t:g}, {s:g}] is out of range; t (fraction of the duration) "
                "and s (fraction of the path) must lie in [0, 1]"
            )
    for i in range(1, len(k)):
        if k[i, 0] <= k[i - 1, 0]:
            raise MotionError(
                f"{where}[{i}]: t = {k[i, 0]:g} does not increase after {k[i - 1, 0]:g} "
                f"(keys[{i - 1}]); key times must increase strictly (no duplicates)"
            )
        if k[i, 1] < k[i - 1, 1]:
            raise MotionError(
                f"{where}[{i}]: s = {k[i, 1]:g} decreases after {k[i - 1, 1]:g} "
                f"(keys[{i - 1}]); distance keys must not decrease (no moving backwards)"
            )
    if k[0, 0] == 0.0 and k[0, 1] != 0.0:
        raise MotionError(f"{where}[0]: at t = 0 the distance must be s = 0; got {k[0, 1]:g}")
    if k[-1, 0] == 1.0 and k[-1, 1] != 1.0:
        raise MotionError(
            f"{where}[{len(k) - 1}]: at t = 1 the distance must be s = 1 (the clip covers "
            f"the path in its duration); got {k[-1, 1]:g}"
        )
    rows = [tuple(r) for r in k.tolist()]
    if rows[0][0] > 0.0:
        rows.insert(0, (0.0, 0.0))
    if rows[-1][0] < 1.0:
        rows.append((1.0, 1.0))
    return tuple((float(t), float(s)) for t, s in rows)
