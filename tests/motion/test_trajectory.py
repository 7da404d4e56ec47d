"""The seed's timing along a path.

The seed's timing: constant speed under a constant velocity curve (measured by an independent
quadrature between frames), the naive u-timing's uneven speed, frame times.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from nlpik.errors import MotionError
from nlpik.motion.paths import motion_path
from nlpik.motion.trajectory import frame_times, path_motion
from nlpik.motion.velocity import velocity_curve

P = np.array([[0, 0, 0], [2.0, 0, 0], [2.2, 0.3, 0], [1.5, 1.2, 0.5], [0, 1.0, 1.0]])


def _arc(path, a, b):
    return quad(
        lambda x: np.linalg.norm(path.derivative(x)),
        a,
        b,
        epsabs=1e-13,
        epsrel=1e-13,
        limit=200,
        points=[p for p in path.breaks if a < p < b] or None,
    )[0]


def test_constant_velocity_curve_gives_constant_speed_within_1e6():
    m = path_motion(motion_path("catmull-rom", P), velocity_curve("constant"), 3.0)
    t = frame_times(3.0, 30)
    u = m.parameter(t)
    steps = np.array([_arc(m.path, a, b) for a, b in zip(u[:-1], u[1:], strict=False)])
    speed = steps / np.diff(t)
    expected = m.length / 3.0
    assert np.max(np.abs(speed / expected - 1)) < 1e-6
    assert np.allclose(m.position(t[[0, -1]]), P[[0, -1]], atol=1e-12)


def test_naive_parameter_timing_does_not_give_constant_speed():
    m = path_motion(motion_path("catmull-rom", P), velocity_curve("constant"), 3.0)
    t = frame_times(3.0, 30)
    u = m.naive_parameter(t)
    speed = np.array([_arc(m.path, a, b) for a, b in zip(u[:-1], u[1:], strict=False)]) / np.diff(t)
    assert speed.max() / speed.min() > 1.5  # segments of unequal length at equal u-spans


def test_eased_speed_follows_the_curve():
    m = path_motion(motion_path("natural", P), velocity_curve("sine"), 2.0)
    t = np.linspace(0, 2, 401)
    u = m.parameter(t)
    s = np.concatenate(
        [[0.0], np.cumsum([_arc(m.path, a, b) for a, b in zip(u[:-1], u[1:], strict=False)])]
    )
    assert np.allclose(s, m.length * (1 - np.cos(np.pi * t / 2)) / 2, atol=1e-9 * m.length)


def test_frame_times_and_their_errors():
    assert np.allclose(frame_times(1.0, 4), [0, 0.25, 0.5, 0.75, 1.0])
    assert len(frame_times(1.0, 30)) == 31 and frame_times(0.5, 3)[-1] == pytest.approx(1 / 3)
    with pytest.raises(MotionError, match="motion.duration: must be a positive"):
        frame_times(-1.0, 30)
    with pytest.raises(MotionError, match="motion.fps: must be a positive"):
        frame_times(1.0, 0)
