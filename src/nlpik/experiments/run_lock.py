"""One ``nlpik run`` at a time per output folder: an exclusive lock held for the whole run.

The lock is ``flock`` on a file beside the folder (``.<name>.lock`` in its parent), not inside
it: the runner may move a finished run's folder aside before starting afresh, and a lock inside
would move with it.  The kernel drops the lock when its process ends, however it ends (SIGKILL
included), so a crashed run never blocks the next; the file records the holder's pid, host and
start time for the refusal's message, and is removed when the run ends.  A second run into the
same folder is refused at once with one line naming the holder; it never waits and never writes.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
from pathlib import Path

from nlpik.errors import NlpikError
from nlpik.experiments import metadata


class RunLocked(NlpikError, RuntimeError):
    """Another ``nlpik run`` holds the output folder."""


def lock_path(out: Path) -> Path:
    """Where the lock of output folder ``out`` lives: ``<parent>/.<name>.lock``."""
    out = Path(out).resolve()
    return out.parent / f".{out.name}.lock"


class RunLock:
    """``with RunLock(out):`` — hold ``out`` for this process, or raise :class:`RunLocked`."""

    def __init__(self, out: str | Path) -> None:  # noqa: D107
        self.out = Path(out)
        self.path = lock_path(self.out)
        self.fd: int | None = None

    def __enter__(self) -> RunLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _holder(fd)
                os.close(fd)
                raise RunLocked(
                    f"{self.out} is being written by another nlpik run ({holder}); wait for it "
                    "to finish or choose another --out"
                ) from None
            # the file may have been removed (its run ended) between our open and our lock:
            # then another run may lock a new file of that name; ours must be the one on disk
            try:
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        info = {"pid": os.getpid(), "host": socket.gethostname(), "started": metadata.now()}
        os.ftruncate(fd, 0)
        os.write(fd, json.dumps(info).encode())
        self.fd = fd
        return self

    def __exit__(self, *exc) -> None:
        if self.fd is None:
            return
        try:
            os.unlink(self.path)  # while still held: no other run has it now
        except FileNotFoundError:
            pass
        os.close(self.fd)  # releases the lock
        self.fd = None


def _holder(fd: int) -> str:
    try:
        info = json.loads(os.pread(fd, 4096, 0) or b"{}")
    except ValueError:
        info = {}
    if not info:
        return "holder unknown"
    return f"pid {info.get('pid')} on {info.get('host')}, started {info.get('started')}"
