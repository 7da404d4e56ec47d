"""Velocity curves: ends, monotonicity, rates against finite differences, closed forms, errors."""

from __future__ import annotations

import numpy as np
import pytest

from nlpik.errors import MotionError
from nlpik.motion.velocity import velocity_curve

CURVES = [
    velocity_curve("constant"),
    velocity_curve("sine"),
    velocity_curve("sine", "in"),
    velocity_curve("sine", "out"),
    velocity_curve("smoothstep"),
    velocity_curve("smoothstep", "in"),
    velocity_curve("smoothstep", "out"),
    velocity_curve("trapezoid", accelerate=0.2, decelerate=0.3),
    velocity_curve("trapezoid", accelerate=0.0, decelerate=0.5),
    velocity_curve("keys", keys=[[0.25, 0.1], [0.5, 0.5], [0.8, 0.7]]),
]


@pytest.mark.parametrize("v", CURVES, ids=lambda v: v.describe())
def test_curve_covers_the_path_monotonically_with_its_rate_as_derivative(v):
    assert v.fraction(0.0) == 0.0 and v.fraction(1.0) == 1.0
    tau = np.linspace(0, 1, 2001)
    s = v.fraction(tau)
    assert np.all(np.diff(s) >= -1e-15)
    h = 1e-7
    x = np.linspace(0.013, 0.987, 97)
    fd = (v.fraction(x + h) - v.fraction(x - h)) / (2 * h)
    assert np.allclose(v.rate(x), fd, atol=2e-5)
    # the mean speed is the path over the duration: integral of the rate is 1
    assert np.trapezoid(v.rate(tau), tau) == pytest.approx(1.0, abs=1e-5)


def test_closed_forms():
    tau = np.linspace(0, 1, 11)
    assert np.allclose(velocity_curve("sine").fraction(tau), (1 - np.cos(np.pi * tau)) / 2)
    assert np.allclose(velocity_curve("sine", "in").fraction(tau), 1 - np.cos(np.pi * tau / 2))
    assert np.allclose(velocity_curve("sine", "out").fraction(tau), np.sin(np.pi * tau / 2))
    assert np.allclose(velocity_curve("smoothstep").fraction(tau), 3 * tau**2 - 2 * tau**3)
    trap = velocity_curve("trapezoid", accelerate=0.25, decelerate=0.25)
    assert trap.rate(0.5) == pytest.approx(1 / (1 - 0.25))  # cruise speed
    assert np.allclose(trap.rate([0.0, 1.0]), 0.0)
    assert velocity_curve("sine").rate(0.0) == 0.0 and velocity_curve("smoothstep").rate(1.0) == 0.0


def test_keys_pass_through_and_ends_are_added():
    v = velocity_curve("keys", keys=[[0.25, 0.1], [0.5, 0.5], [0.8, 0.7]])
    assert v.keys[0] == (0.0, 0.0) and v.keys[-1] == (1.0, 1.0)
    assert np.allclose(v.fraction([0.25, 0.5, 0.8]), [0.1, 0.5, 0.7], atol=1e-15)
    flat = velocity_curve("keys", keys=[[0.0, 0.0], [0.4, 0.5], [0.6, 0.5], [1.0, 1.0]])
    # a pause stays a pause
    assert np.all(np.abs(flat.fraction(np.linspace(0.4, 0.6, 9)) - 0.5) < 1e-15)


@pytest.mark.parametrize(
    "kwargs,needle",
    [
        (dict(kind="keys", keys=[[0.2, 0.3], [0.5, 0.2]]), "velocity.keys[1]: s = 0.2 decreases"),
        (
            dict(kind="keys", keys=[[0.2, 0.3], [0.2, 0.4]]),
            "velocity.keys[1]: t = 0.2 does not increase",
        ),
        (dict(kind="keys", keys=[[0.2, 1.3]]), "velocity.keys[0]: [0.2, 1.3] is out of range"),
        (dict(kind="keys", keys=[[1.0, 0.8]]), "must be s = 1"),
        (dict(kind="keys", keys=[1, 2]), "[t, s] pairs"),
        (
            dict(kind="trapezoid", accelerate=0.7, decelerate=0.5),
            "accelerate + decelerate = 1.2 > 1",
        ),
        (dict(kind="trapezoid", accelerate=-0.1), "velocity.accelerate"),
        (dict(kind="linear"), "valid: 'constant'"),
        (dict(kind="sine", ease="inout"), "valid: 'in-out'"),
    ],
)
def test_bad_curves_are_one_line_errors(kwargs, needle):
    with pytest.raises(MotionError) as e:
        velocity_curve(**kwargs, what="cfg.toml: velocity")
    assert (
        needle in str(e.value)
        and str(e.value).startswith("cfg.toml: velocity")
        and "\n" not in str(e.value)
    )
