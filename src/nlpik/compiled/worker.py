"""A builder process: ``python -m nlpik.compiled.worker JOB LOCK`` (started by
:func:`nlpik.compiled.background.request`).

At a lower priority than the solves beside it, it reads the job (a pickled
``("module:function", args)``), calls that function — which builds an artefact into the cache and
stores it under a temporary name first — and removes the job and the lock when it ends, however
it ends.  A SIGTERM from its parent ends it through ``SystemExit``, so its temporary folders are
removed too; so does its parent's death (it watches for it), when that parent could not end its
builders itself.
"""

from __future__ import annotations

import importlib
import os
import pickle
import signal
import sys
import threading
import time
from pathlib import Path


def _terminated(signum, frame):
    raise SystemExit(128 + signum)


def _orphaned(parent: int) -> None:
    """End this builder's process group (its compiler too) when its parent is gone — killed
    before it could end its builders itself."""
    while os.getppid() == parent:
        time.sleep(0.5)
    os.killpg(os.getpgrp(), signal.SIGTERM)


def main(argv: list[str]) -> int:
    """Run the job in ``argv[0]``, then remove it and the lock ``argv[1]`` (``argv[2]``: the
    parent's pid, so that a parent already gone when this starts is seen too)."""
    spec, lock = Path(argv[0]), Path(argv[1])
    parent = int(argv[2]) if len(argv) > 2 else os.getppid()
    signal.signal(signal.SIGTERM, _terminated)
    try:
        threading.Thread(target=_orphaned, args=(parent,), daemon=True).start()
        os.nice(10)  # the solves beside it come first
        target, args = pickle.loads(spec.read_bytes())
        module, _, name = target.partition(":")
        getattr(importlib.import_module(module), name)(*args)
        return 0
    finally:
        spec.unlink(missing_ok=True)
        lock.unlink(missing_ok=True)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
