"""What a run records about where it ran: library versions, machine, git commit, times."""

from __future__ import annotations

import datetime as dt
import os
import platform
import shlex
import subprocess
import sys
from importlib import metadata
from pathlib import Path

#: Distributions whose versions run.json records (missing ones are recorded as null).
PACKAGES = (
    "nlpik",
    "casadi",
    "nlopt",
    "numpy",
    "scipy",
    "pyarrow",
    "pandas",
    "dask",
    "distributed",
)


def now() -> str:
    """The local time, ISO 8601 with offset, to the second."""
    return dt.datetime.now().astimezone().isoformat(timespec="seconds")


def versions() -> dict[str, str | None]:
    """Versions of Python and of :data:`PACKAGES`."""
    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def cpu_model() -> str:
    """The CPU model name from /proc/cpuinfo (platform.processor() elsewhere)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def memory_gb() -> float | None:
    """Total memory [GB] from /proc/meminfo (None when unknown)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                return round(int(line.split()[1]) / 1024**2, 2)
    except (OSError, ValueError, IndexError):
        pass
    return None


def machine() -> dict:
    """CPU model, core count, platform, memory, load average."""
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        load = None
    return {
        "cpu": cpu_model(),
        "nproc": os.cpu_count(),
        "platform": platform.platform(),
        "memory_gb": memory_gb(),
        "loadavg": load,
    }


def git_commit(path: str | Path | None = None) -> tuple[str | None, bool | None]:
    """(commit, dirty) of the git checkout holding ``path`` (default: the nlpik source), or
    (None, None)."""
    import nlpik

    where = Path(path or Path(nlpik.__file__).parent)

    def git(*args: str, at: str | Path = where) -> str:
        out = subprocess.run(
            ["git", "-C", str(at), *args], capture_output=True, text=True, timeout=10, check=True
        )
        return out.stdout.strip()

    try:
        commit = git("rev-parse", "HEAD")
        # the code's state: reports a study writes (tracked files under reports/) do not make it
        # dirty
        top = git("rev-parse", "--show-toplevel")
        status = git(
            "status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)reports", at=top
        )
        dirty = status != ""
    except (OSError, subprocess.SubprocessError):
        return None, None
    return commit or None, dirty


def command_line(argv: list[str] | None = None) -> str:
    """The command that is running, as a user would type it: ``nlpik run ...`` for the CLI, else
    ``python <script> ...`` (paths relative to the current directory where they lie below it)."""
    argv = list(sys.argv if argv is None else argv)
    if not argv:
        return ""
    head = Path(argv[0])
    if head.name in ("nlpik", "__main__.py") or head.name.startswith("nlpik"):
        words = ["nlpik", *argv[1:]]
    else:
        try:
            shown = str(head.resolve().relative_to(Path.cwd().resolve()))
        except ValueError:
            shown = str(head)
        words = ["python", shown, *argv[1:]]
    return shlex.join(words)
