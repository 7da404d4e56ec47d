"""solve_batch against solve() target by target, across blocks and workers, judged on FK."""

from __future__ import annotations

import numpy as np
import pytest

from nlpik.batch import engine, solve_batch
from nlpik.batch.compiled import MET, BlockLoop
from nlpik.goals import PoseGoal, PositionGoal, random_reachable_goals
from nlpik.kinematics.fk import kinematics
from nlpik.problem.builder import build_problem
from nlpik.solvers import Status, solve

TEMPLATE = ["pose:tip"]


@pytest.fixture(scope="module")
def pose_problem(chain7):
    goals, _ = random_reachable_goals(chain7, TEMPLATE, 0)
    pr = build_problem(chain7, goals)
    P = np.array([pr.pack(random_reachable_goals(chain7, TEMPLATE, 500 + s)[0]) for s in range(60)])
    return pr, P


def test_each_row_is_the_solve_of_its_target_alone_with_the_shared_starts(pose_problem):
    """starts='shared' draws restarts as fastpath does for every solve: the same answers."""
    pr, P = pose_problem
    st = {"max_restarts": 20}
    res = solve_batch(pr, P, solver="fastpath", settings=st, starts="shared", block=16)
    assert res.meta["route"] == "compiled"
    for i in range(len(P)):
        one = solve(pr, "fastpath", {**st, "history": False}, p=P[i])
        np.testing.assert_array_equal(res.q[i], one.q)
        assert res.iterations[i] == one.iterations
        assert res[i].status == one.status and res.success[i] == one.success
        for got, want in zip(res[i].goal_errors, one.goal_errors, strict=True):
            for k in want:
                assert got[k] == pytest.approx(want[k], rel=1e-9, abs=1e-13)
    assert res.attempts.max() > 1  # restarts were exercised


def test_an_undecided_certificate_is_judged_as_solve_judges_it(chain7):
    """A weight-0 position goal leaves the verdict undecided: the loop stops for the judge, which
    accepts a start at the target's own solution (odd rows) and rejects the rest pose."""
    kin = kinematics(chain7)
    drawn = [random_reachable_goals(chain7, TEMPLATE, 40 + s) for s in range(12)]

    def zero(q):  # met where the pose goal is (the judge asks every goal to be met)
        return PositionGoal("mid", tuple(kin.pose(q, "mid")[:3, 3]), weight=0.0)

    pr = build_problem(chain7, [drawn[0][0][0], zero(drawn[0][1])])
    P = np.array([pr.pack([g[0], zero(q)]) for g, q in drawn])
    Q0 = np.array([q if s % 2 else chain7.rest for s, (_, q) in enumerate(drawn)])
    st = {"max_restarts": 5}
    res = solve_batch(pr, P, q0=Q0, solver="fastpath", settings=st, starts="shared")
    for i in range(len(P)):
        one = solve(pr, "fastpath", {**st, "history": False}, q0=Q0[i], p=P[i])
        np.testing.assert_array_equal(res.q[i], one.q)
        assert res.iterations[i] == one.iterations and res.success[i] == one.success
    assert (res.iterations[1::2] == 0).all() and res.success[1::2].all()


@pytest.mark.parametrize("starts", ["random", "library"])
def test_answers_do_not_depend_on_blocks_slots_or_workers(pose_problem, starts, monkeypatch):
    pr, P = pose_problem
    monkeypatch.setattr(engine, "MIN_PER_WORKER", 1)  # 60 targets on two forked workers
    runs = [
        solve_batch(pr, P, starts=starts, block=b, slots=s, workers=w)
        for b, s, w in ((64, 1024, 1), (7, 16, 1), (9, 8, 2))
    ]
    assert [r.meta["workers_used"] for r in runs] == [1, 1, 2]
    for r in runs[1:]:
        np.testing.assert_array_equal(r.q, runs[0].q)
        np.testing.assert_array_equal(r.iterations, runs[0].iterations)
        np.testing.assert_array_equal(r.status, runs[0].status)
    assert runs[0].success_rate == 1.0


def test_a_small_batch_runs_on_one_process_per_min_per_worker_targets(pose_problem, monkeypatch):
    """Forking a worker costs more than it saves on a few targets: 60 targets with
    MIN_PER_WORKER = 40 run on one process whatever ``workers`` says, 80 on two, 120 on three."""
    pr, P = pose_problem
    monkeypatch.setattr(engine, "MIN_PER_WORKER", 40)
    used = [
        solve_batch(pr, T, workers=w, block=16).meta["workers_used"]
        for T, w in ((P, 4), (np.vstack([P, P[:20]]), 4), (np.vstack([P, P]), 4), (P, 1))
    ]
    assert used == [1, 2, 3, 1]
    # and never more than the blocks: 120 targets in one block run in this process
    assert solve_batch(pr, np.vstack([P, P]), workers=4).meta["workers_used"] == 1


def test_restart_starts_follow_the_target_not_its_neighbours(pose_problem):
    """Target i solved alone (a batch of one row holding it at index i) is row i of the batch."""
    pr, P = pose_problem
    full = solve_batch(pr, P, starts="random")
    hard = int(np.argmax(full.attempts))
    assert full.attempts[hard] > 1
    part = solve_batch(pr, P[hard - 3 : hard + 1], starts="random")
    # the same target at another index draws other restarts: its rows are indices, not order
    shifted = part.take([3])
    if shifted.attempts[0] > 1:
        assert not np.array_equal(shifted.q[0], full.q[hard])
    padded = np.vstack([np.repeat(P[:1], hard, axis=0), P[hard : hard + 1]])
    alone = solve_batch(pr, padded, starts="random")
    np.testing.assert_array_equal(alone.q[hard], full.q[hard])


def test_success_is_judged_on_fk_not_on_the_loop(pose_problem, monkeypatch):
    """A loop that claims every start met is overruled by recomputed FK."""
    pr, P = pose_problem
    real = BlockLoop.start

    def liar(self, Q, Pm):
        X = real(self, Q, Pm)
        X[:, self.status] = MET
        return X

    monkeypatch.setattr(BlockLoop, "start", liar)
    res = solve_batch(pr, P, starts="random")
    assert not res.success.any()
    assert set(res.statuses) == {Status.LOCAL_MINIMUM.value}
    # the reported errors are the FK of the returned joints, against each row's own target
    kin = kinematics(pr.figure)
    for i in range(5):
        T = kin.pose(res.q[i], "tip")
        goal = pr.goals_at(P[i])[0][0]
        assert res.errors["pose:tip"]["position"][i] == pytest.approx(
            np.linalg.norm(T[:3, 3] - np.array(goal.target)), rel=1e-9
        )


def test_a_target_out_of_reach_marks_its_own_row(chain7, pose_problem):
    pr, P = pose_problem
    P = P[:10].copy()
    far = pr.pack([PoseGoal("tip", (5.0, 0, 0), (1, 0, 0), (0, 1, 0))])
    P[4] = far
    res = solve_batch(pr, P, settings={"fast_settings": {"max_restarts": 3}})
    assert not res.success[4] and res.statuses[4] == "local_minimum"
    assert res.attempts[4] == 4
    assert res.success[np.arange(10) != 4].all()


def test_a_failing_compiled_call_marks_its_own_block_and_the_rest_is_solved(
    pose_problem, monkeypatch
):
    """The first compiled chunk raises: the targets in flight then (block 0: one block of 8
    fills the 8 slots) end ``error`` with the reason, every other block is solved as before."""
    pr, P = pose_problem
    want = solve_batch(pr, P, starts="random", block=8, slots=8)
    real, calls = BlockLoop.run, []

    def fail_once(self, X, Pm):
        calls.append(len(X))
        if len(calls) == 1:
            raise RuntimeError("compiled call failed")
        return real(self, X, Pm)

    monkeypatch.setattr(BlockLoop, "run", fail_once)
    res = solve_batch(pr, P, starts="random", block=8, slots=8)
    assert list(set(res.statuses[:8])) == ["error"]
    assert res.reason[0] == "error: RuntimeError: compiled call failed"
    np.testing.assert_array_equal(res.q[8:], want.q[8:])
    assert res.success[8:].all() and not res.success[:8].any()


def test_per_target_route_is_solve_row_by_row(pose_problem):
    pr, P = pose_problem
    res = solve_batch(pr, P[:8], solver="dls", settings={"max_iter": 50}, q0=pr.figure.rest)
    assert res.meta["route"] == "per-target"
    for i in range(8):
        one = solve(pr, "dls", {"max_iter": 50, "history": False}, p=P[i])
        np.testing.assert_array_equal(res.q[i], one.q)
        assert res.reason[i] == one.raw_status and res.success[i] == one.success


def test_goal_lists_are_packed_once_and_q0_per_target(chain7, pose_problem):
    pr, P = pose_problem
    goals = [random_reachable_goals(chain7, TEMPLATE, 500 + s)[0] for s in range(6)]
    Q0 = chain7.random_q(3, 6)
    a = solve_batch(pr, goals, q0=Q0, starts="random")
    b = solve_batch(pr, P[:6], q0=Q0, starts="random")
    np.testing.assert_array_equal(a.q, b.q)
    c = solve_batch(pr, P[:6], starts="random")  # from the rest pose
    assert not np.array_equal(a.q, c.q)
