"""Builds that run beside the solves: one builder process per artefact, switched in when done.

:func:`request` starts ``python -m nlpik.compiled.worker`` in its own process group to build an
artefact into the cache (the worker calls a builder function by name — ``"module:function"`` —
with pickled arguments, so this package names nothing above it).  The caller goes on with code
that needs no C compiler (CasADi's virtual machine) and asks :meth:`Job.ready` between solves;
once the library is in the cache it loads it, and every later process loads it at once.

- **One builder per artefact.** A lock file ``PREFIX-KEY.lock`` (created exclusively, holding the
  builder's pid) keeps a second process from starting the same build; it waits for the library
  instead.  A lock whose process is gone is stale and taken over.
- **Nothing left behind.** When the process that started builders exits, the unfinished ones are
  ended (their whole process group: the compiler too) and their lock, job and temporary files
  removed; a killed build has only ever written temporary names
  (:func:`~nlpik.compiled.cache.store`).
- **On or off.** ``$NLPIK_BUILD=off`` (or :func:`set_enabled`) turns background builds off: the
  code runs in the VM unless its library is already in the cache.  One-shot commands
  (``nlpik solve``) and the test suite do so.
"""

from __future__ import annotations

import atexit
import os
import pickle
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from nlpik.compiled import cache

#: The environment variable that switches background builds off (``off``).
ENV = "NLPIK_BUILD"
_override: bool | None = None
_jobs: dict[str, Job] = {}


def enabled() -> bool:
    """Whether background builds may start in this process."""
    if _override is not None:
        return _override
    return os.environ.get(ENV, "").strip().lower() not in ("off", "0", "no", "false")


def set_enabled(flag: bool | None) -> None:
    """Allow (True) or forbid (False) background builds in this process; None: as ``$NLPIK_BUILD``
    says."""
    global _override
    _override = flag


@dataclass
class Job:
    """A background build of artefact ``prefix``-``key`` (``proc`` None: another process builds
    it, this one only waits for the library)."""

    prefix: str
    key: str
    proc: subprocess.Popen | None = None
    owner: int = field(default_factory=os.getpid)
    files: tuple[Path, ...] = ()  # the lock and job files this process made
    queued: tuple | None = None  # (target, args) while it waits for the builder before it

    @property
    def path(self) -> Path:
        """Where the library will be."""
        return cache.library_path(self.prefix, self.key)

    def ready(self) -> bool:
        """Whether the library is in the cache now (and, if not, the next queued build is
        started when no builder of this process runs)."""
        _pump()
        return self.path.is_file()

    def running(self) -> bool:
        """Whether a builder is at work on it or it waits for its turn (this process's, or
        another's lock)."""
        _pump()
        if self.queued is not None:
            return True
        if self.proc is not None:
            return self.proc.poll() is None
        return _lock_holder(_lock(self.prefix, self.key)) is not None

    def end(self) -> None:
        """Stop this process's builder if it still runs, and remove what it left."""
        if self.proc is None or self.owner != os.getpid():
            return
        if self.proc.poll() is None:
            _signal_group(self.proc.pid, signal.SIGTERM)  # the worker cleans up on SIGTERM
            try:
                self.proc.wait(timeout=3)
            except subprocess.TimeoutExpired:
                pass
        # whatever of its group is left (the compiler, a worker that did not stop): killed
        for _ in range(100):
            if not _signal_group(self.proc.pid, signal.SIGKILL):
                break
            time.sleep(0.01)
        if self.proc.poll() is None:
            self.proc.wait()
        for p in self.files:
            p.unlink(missing_ok=True)
        for p in cache.cache_dir().glob(f".*.{self.proc.pid}.part"):
            p.unlink(missing_ok=True)


def _signal_group(pgid: int, sig: int) -> bool:
    """Send ``sig`` to process group ``pgid``; False when no live process is left in it (a
    zombie that no one reaps yet, as under an init that does not, does not count)."""
    try:
        os.killpg(pgid, sig)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return bool(live_in_group(pgid)) if Path("/proc").is_dir() else True


def live_in_group(pgid: int) -> list[int]:
    """The pids of the processes of group ``pgid`` that are not zombies (Linux: /proc)."""
    out = []
    for stat_file in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat_file.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":  # state, ppid, pgrp, ...
            out.append(int(stat_file.parent.name))
    return out


def _lock(prefix: str, key: str) -> Path:
    return cache.cache_dir() / f"{prefix}-{key}.lock"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _lock_holder(lock: Path) -> int | None:
    """The pid of the live process holding ``lock``, or None (no lock, or a stale one)."""
    try:
        pid = int(lock.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return None
    return pid if _alive(pid) else None


def request(prefix: str, key: str, target: str, args: tuple) -> Job | None:
    """Build artefact ``prefix``-``key`` in the background by calling ``target``
    (``"module:function"``) with ``args`` in a builder process.  None when background builds
    are off; the same job when it was requested before in this process.  One builder runs at
    a time per process (the others wait in turn, at a lower priority than the solves: the
    machine keeps a core for them)."""
    job = _jobs.get(f"{prefix}-{key}")
    if job is not None:
        return job
    if not enabled():
        return None
    job = Job(prefix, key, queued=(target, args))
    _jobs[f"{prefix}-{key}"] = job
    _pump()
    return job


def _pump() -> None:
    """Start the oldest queued build when no builder of this process runs."""
    mine = [j for j in _jobs.values() if j.owner == os.getpid()]
    if any(j.proc is not None and j.proc.poll() is None for j in mine):
        return
    for job in mine:
        if job.queued is not None:
            target, args = job.queued
            job.queued = None
            _start(job, target, args)
            if job.proc is not None:
                return


def _start(job: Job, target: str, args: tuple) -> None:
    """Spawn the builder of ``job`` unless its library is there or another process holds its
    lock."""
    prefix, key = job.prefix, job.key
    folder = cache.cache_dir()
    folder.mkdir(parents=True, exist_ok=True, mode=0o700)
    lock = _lock(prefix, key)
    if not job.path.is_file():
        if _lock_holder(lock) is None:
            lock.unlink(missing_ok=True)  # stale: its builder is gone
            try:
                fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600)
            except FileExistsError:  # another process took it just now
                fd = None
            if fd is not None:
                os.write(fd, f"{os.getpid()}\n".encode())  # this process's, until the builder's
                os.close(fd)
                spec = folder / f".{prefix}-{key}.{os.getpid()}.job"
                spec.write_bytes(pickle.dumps((target, args)))
                proc = subprocess.Popen(
                    [
                        sys.executable,
                        "-m",
                        "nlpik.compiled.worker",
                        str(spec),
                        str(lock),
                        str(os.getpid()),
                    ],  # fmt: skip
                    stdin=subprocess.DEVNULL,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                    start_new_session=True,  # its own process group: ended with its compiler
                    env={**os.environ, cache.EXACT_ENV: str(folder), ENV: "off"},
                )
                lock.write_text(f"{proc.pid}\n")
                job.proc, job.files = proc, (lock, spec)


def jobs() -> list[Job]:
    """The background builds this process requested."""
    return list(_jobs.values())


@atexit.register
def end_all() -> None:
    """End this process's unfinished builders and remove what they left (at exit)."""
    for job in list(_jobs.values()):
        job.end()
    _jobs.clear()
