"""Helpers of the Dask tests: a worker plugin that registers the fake back ends in worker processes.

Dask's worker processes are spawned interpreters, so the fake back ends of
``experiment_helpers`` (registered in the test process by the ``fake_solvers`` fixture) must be
registered in them too: :class:`FakeSolvers` does that on every worker, restarted ones included.
The workers import this module by name; spawned processes inherit the test process's
``sys.path``, which holds this folder.
"""

from __future__ import annotations

from distributed import WorkerPlugin

from nlpik.solvers.base import Solver


class SpinningSolver(Solver):
    """A back end stuck in C code with the interpreter lock held (``sum`` over a huge range)."""

    name = "test-spin"
    family = "test"
    description = "test double"

    def run(self, problem, prepared, q0, p, settings, recorder):
        """Spin for hours."""
        return sum(range(10**14))


class FakeSolvers(WorkerPlugin):
    """Register the fake back ends (raise, hang, exit, slow, spin) on each worker."""

    name = "nlpik-test-fake-solvers"

    def setup(self, worker) -> None:
        """Register them in the worker's process."""
        from experiment_helpers import FAKES

        from nlpik.solvers.base import register

        for cls in (*FAKES, SpinningSolver):
            register(cls)


class SlowBuilds(WorkerPlugin):
    """Make every problem build on the worker take ``seconds`` longer (a large figure's build),
    restored at teardown."""

    name = "nlpik-test-slow-builds"

    def __init__(self, seconds: float) -> None:  # noqa: D107
        self.seconds = seconds

    def setup(self, worker) -> None:
        """Wrap the worker module's ``build`` with a sleep."""
        import time

        from nlpik.experiments import worker as w

        original = w.build

        def slow(spec):
            time.sleep(self.seconds)
            return original(spec)

        slow.original = original
        w.build = slow

    def teardown(self, worker) -> None:
        """Put the original ``build`` back."""
        from nlpik.experiments import worker as w

        w.build = getattr(w.build, "original", w.build)


def driver_command(helpers_dir: str) -> list[str]:
    """``python -c ...``: register the fake back ends, then run ``nlpik`` with the arguments."""
    import sys

    code = (
        f"import sys; sys.path.insert(0, {helpers_dir!r}); "
        "from experiment_helpers import FAKES; from nlpik.solvers.base import register; "
        "[register(c) for c in FAKES]; from nlpik.cli import main; sys.exit(main(sys.argv[1:]))"
    )
    return [sys.executable, "-c", code]
