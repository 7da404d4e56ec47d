"""`nlpik run` pays for the batch engine only when a goal set runs as a batch: importing it
(scipy.spatial's k-d trees among it) cost every command 0.25-0.4 s of start-up before its first
case.  Checked in a fresh interpreter, as a user's command starts."""

from __future__ import annotations

import subprocess
import sys

SCRIPT = """
import sys
from nlpik.cli import main
assert main(["run", "--dry-run"]) == 0
heavy = sorted(m for m in ("nlpik.batch.engine", "nlpik.batch.starts", "scipy.spatial")
               if m in sys.modules)
print("heavy:" + ",".join(heavy))
"""


def test_a_run_without_batch_goal_sets_does_not_import_the_batch_engine():
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip().splitlines()[-1] == "heavy:", out.stdout[-500:]
