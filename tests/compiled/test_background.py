"""Builds beside the solves: no solve waits on the C compiler, and nothing is left behind.

- a new structure is solved at once in CasADi's VM while its library is built in a builder
  process; a later solve switches to it, with the same success;
- a build ended before it finishes leaves no library, no temporary file, no lock and no process
  (the compiler of its process group included);
- builders end with the process that started them;
- one builder per artefact: while another live process holds the lock, none is started.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time

from nlpik.compiled import background
from nlpik.figure.builtin import chain
from nlpik.goals import PoseGoal, PositionGoal, random_reachable_goals
from nlpik.problem.builder import build_problem
from nlpik.solvers import solve

QUIET = {"history": False}


def _gone(pid: int) -> bool:
    """No live process left in the group ``pid`` leads (zombies aside: no init reaps them here)."""
    return not background.live_in_group(pid)


def test_a_new_structure_runs_in_the_vm_at_once_then_switches_to_its_library(builds):
    fig = chain(3, axes="zy")
    pr = build_problem(fig, [PositionGoal("tip", (0.4, 0.3, 0.1))])
    first = solve(pr, "fastpath", QUIET)
    assert first.success and "CasADi VM" in first.message and first.setup_time < 5.0
    deadline = time.perf_counter() + 120
    res = first
    while "compiled" not in res.message and time.perf_counter() < deadline:
        time.sleep(0.2)
        res = solve(pr, "fastpath", QUIET, p=pr.pack([PositionGoal("tip", (0.3, 0.4, 0.2))]))
        assert res.success
    assert "compiled" in res.message, "the background build never switched in"
    assert len(list(builds.glob("fastpath-*.so"))) == 1
    # the loop's builder is done and gone (the judge's FK builds after it, in turn); it removes
    # its lock just after the library is in place, so give it a moment
    deadline = time.perf_counter() + 10
    while list(builds.glob("fastpath-*.lock")) and time.perf_counter() < deadline:
        time.sleep(0.05)
    assert not list(builds.glob("fastpath-*.lock")) and not list(builds.glob(".fastpath-*.part"))


def test_a_build_ended_before_it_finishes_leaves_nothing(builds):
    fig = chain(16, axes="zy")
    goals, _ = random_reachable_goals(fig, ["pose:tip"], 3)
    pr = build_problem(fig, goals)
    job = background.request(
        "fastpath", "ended", "nlpik.solvers.fastpath.build:build_library", (pr, 2, 10)
    )
    time.sleep(2.0)  # importing, building the step, compiling
    assert job.running()
    job.end()
    assert _gone(job.proc.pid)
    assert not list(builds.glob("*.so")) and not list(builds.glob(".*.part"))
    assert not list(builds.glob("*.lock")) and not list(builds.glob(".*.job"))


def test_builders_end_with_the_process_that_started_them(builds):
    code = textwrap.dedent(
        """
        from nlpik.compiled import background
        from nlpik.figure.builtin import chain
        from nlpik.goals import PoseGoal
        from nlpik.problem.builder import build_problem
        from nlpik.solvers import solve
        background.set_enabled(True)
        pr = build_problem(chain(12), [PoseGoal.from_quat("tip", (0.5, 0.3, 0.2), (1, 0, 0, 0))])
        solve(pr, "fastpath", {"history": False})
        print(" ".join(str(j.proc.pid) for j in background.jobs() if j.proc is not None))
        """
    )
    env = {**os.environ, "NLPIK_CACHE_DIR": str(builds.parent)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    pids = [int(p) for p in out.stdout.split()]
    assert pids  # it started builders (the loop's and the judge's FK)
    assert all(_gone(p) for p in pids)
    assert not list(builds.glob("*.lock")) and not list(builds.glob(".*.part"))
    assert not list(builds.glob(".*.job"))


def test_one_builder_per_artefact(builds):
    builds.mkdir(parents=True, exist_ok=True)
    (builds / "fastpath-held.lock").write_text(f"{os.getpid()}\n")  # a live holder
    pr = build_problem(chain(3), [PoseGoal.from_quat("tip", (0.5, 0.2, 0.1), (1, 0, 0, 0))])
    job = background.request(
        "fastpath", "held", "nlpik.solvers.fastpath.build:build_library", (pr, 2, 10)
    )
    assert job.proc is None and job.running() and not job.ready()
    (builds / "fastpath-held.lock").write_text("999999999\n")  # its holder is gone: stale
    assert not job.running()


def test_a_builder_whose_parent_is_killed_ends_itself(builds):
    """A parent killed outright cannot end its builders: they watch for that and end their own
    process group (the compiler too)."""
    code = textwrap.dedent(
        """
        import os, signal, sys
        from nlpik.compiled import background
        from nlpik.figure.builtin import chain
        from nlpik.goals import PoseGoal
        from nlpik.problem.builder import build_problem
        from nlpik.solvers import solve
        background.set_enabled(True)
        pr = build_problem(chain(40), [PoseGoal.from_quat("tip", (0.5, 0.3, 0.2), (1, 0, 0, 0))])
        solve(pr, "fastpath", {"history": False})
        print(background.jobs()[0].proc.pid, flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    env = {**os.environ, "NLPIK_CACHE_DIR": str(builds.parent)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    pid = int(out.stdout.split()[0])
    deadline = time.perf_counter() + 3  # its build alone takes longer
    while not _gone(pid) and time.perf_counter() < deadline:
        time.sleep(0.1)
    assert _gone(pid)
    assert not list(builds.glob(".*.part")) and not list(builds.glob(".*.job"))
    assert not list(builds.glob("*.lock")) and not list(builds.glob("*.so"))
