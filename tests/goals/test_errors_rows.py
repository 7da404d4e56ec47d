"""Goal.errors_rows: every frame measured against its own targets, as errors() of that goal."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nlpik.figure.io import load_figure
from nlpik.goals.base import Goal
from nlpik.goals.frame_values import frames_at
from nlpik.goals.registry import GOAL_KINDS
from nlpik.goals.targets import random_reachable_goals

N = 12


def _goals(kind: str):
    fig = load_figure("chain-7")
    spec = kind if kind == "posture" else f"{kind}:tip"
    return [random_reachable_goals(fig, [spec], seed)[0][0] for seed in range(N)]


def _frames(seed: int):
    R = Rotation.random(N, random_state=seed).as_matrix()
    return (
        R,
        np.random.default_rng(seed).normal(size=(N, 3)),
        np.random.default_rng(seed).normal(size=(N, 7)),
    )


#: Kinds that read only their own site (the others read more: errors_in, errors_rows_in).
SITE_KINDS = sorted(k for k, c in GOAL_KINDS.items() if c.errors_in is Goal.errors_in)


@pytest.mark.parametrize("kind", SITE_KINDS)
def test_errors_rows_are_each_rows_own_goal_measured_alone(kind):
    goals = _goals(kind)
    values = np.array([g.values() for g in goals])
    R, p, q = _frames(3)
    site = goals[0].site is not None
    got = goals[0].errors_rows(values, R if site else None, p if site else None, q)
    want = [
        g.errors(R[i] if site else None, p[i] if site else None, q[i]) for i, g in enumerate(goals)
    ]
    assert set(got) == set(want[0])
    for k, v in got.items():
        assert v.shape == (N,)
        np.testing.assert_allclose(v, [w[k] for w in want], rtol=1e-9, atol=1e-12, err_msg=kind)


def test_pose_rows_match_scipy_angles_and_distances():
    goals = _goals("pose")
    values = np.array([g.values() for g in goals])
    R, p, q = _frames(4)
    got = goals[0].errors_rows(values, R, p, q)
    Rg = np.stack([values[:, 3:6], values[:, 6:9], np.cross(values[:, 3:6], values[:, 6:9])], -1)
    angle = (Rotation.from_matrix(Rg).inv() * Rotation.from_matrix(R)).magnitude()
    np.testing.assert_allclose(got["orientation"], angle, atol=1e-9)
    np.testing.assert_allclose(got["position"], np.linalg.norm(p - values[:, :3], axis=1))
    # the targets differ from row to row: one goal's target for all rows gives other numbers
    same = goals[0].errors_many(R, p, q)
    assert not np.allclose(same["orientation"][1:], got["orientation"][1:])


@pytest.mark.parametrize("kind", sorted(set(GOAL_KINDS) - set(SITE_KINDS)))
def test_kinds_that_read_more_measure_each_row_at_its_own_values(kind):
    fig = load_figure("chain-7")
    goals = _goals(kind)
    values = np.array([g.values() for g in goals])
    Q = fig.random_q(np.random.default_rng(5), n=N)
    got = goals[0].errors_rows_in(values, frames_at(fig, Q))
    for i, g in enumerate(goals):
        want = g.errors_in(frames_at(fig, Q[i]))
        for k, v in want.items():
            assert got[k][i] == pytest.approx(v, abs=1e-12), (kind, k, i)
