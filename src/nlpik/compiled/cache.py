"""The disk cache of compiled artefacts: where it is, what is in it, loading with a checksum.

An artefact is a shared library ``PREFIX-KEY.so`` (KEY: a hash of everything that decides its
code, :func:`artefact_key`) with its SHA-256 beside it in ``PREFIX-KEY.so.sha256``.  Both are
written under a temporary name in the same folder and renamed into place (:func:`store`), the
library first: a build that fails or is killed leaves no file that a later process loads, and a
library without its checksum, or with one that does not match, is *corrupt* — :func:`load`
deletes it, says so once per process and returns None, so the caller builds it again.

Where: ``$NLPIK_CACHE_DIR/compiled`` if set, else ``$XDG_CACHE_HOME/nlpik/compiled``, else
``~/.cache/nlpik/compiled``.  A folder that other users can write (group or world writable, or
owned by someone else) is not loaded from — a shared library from it would run their code: a
one-line warning, and this process uses a private folder of its own instead.
"""

from __future__ import annotations

import hashlib
import logging
import os
import stat
import tempfile
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

log = logging.getLogger(__name__)

#: Compiler flags of the artefacts (part of their key).
FLAGS: tuple[str, ...] = ("-O2", "-fPIC", "-shared")
_warned: set[str] = set()
_private: dict[str, Path] = {}  # an unsafe folder -> this process's private one instead


#: Set for a builder process: the exact folder its parent uses (a private one, perhaps).
EXACT_ENV = "NLPIK_COMPILED_DIR"


def configured_dir() -> Path:
    """The cache folder the environment names (it may not exist yet, nor be safe)."""
    exact = os.environ.get(EXACT_ENV)
    if exact:
        return Path(exact)
    root = os.environ.get("NLPIK_CACHE_DIR")
    if root:
        return Path(root) / "compiled"
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "nlpik" / "compiled"


def unsafe(path: Path) -> str | None:
    """Why other users could put code in the folder ``path``, or None: it is writable by group
    or others, or owned by another user; not there yet, the folder it would be made in is
    writable by others without the sticky bit (/tmp's is fine)."""
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    try:
        st = p.stat()
    except OSError as exc:
        return f"cannot read it ({exc})"
    others = st.st_mode & (stat.S_IWGRP | stat.S_IWOTH)
    if p == path:
        if hasattr(os, "getuid") and st.st_uid != os.getuid():
            return "it belongs to another user"
        if others:
            return "other users can write it"
    elif others and not st.st_mode & stat.S_ISVTX:
        return f"other users can write {p}, where it would be made"
    return None


def cache_dir() -> Path:
    """The folder compiled artefacts are kept in: the configured one, or — when other users can
    write it — a private folder for this process (with a warning, once)."""
    path = configured_dir()
    key = str(path)
    if key in _private:
        return _private[key]
    why = unsafe(path)
    if why is None:
        return path
    private = Path(tempfile.mkdtemp(prefix="nlpik-compiled-"))  # mode 0700
    _private[key] = private
    say_once(
        f"nlpik: not loading compiled code from {path}: {why} (a shared library from it would "
        f"run their code); using the private folder {private} for this process",
        UserWarning,
    )
    return private


def artefact_key(*parts: str | bytes) -> str:
    """A hex digest of ``parts`` with the CasADi version and :data:`FLAGS`."""
    h = hashlib.sha256()
    for part in (ca.__version__, " ".join(FLAGS), *parts):
        h.update(part if isinstance(part, bytes) else str(part).encode())
        h.update(b"\0")
    return h.hexdigest()[:24]


def source_digest(*modules) -> str:
    """A digest of the source files of ``modules`` (a change in them changes every key)."""
    h = hashlib.sha256()
    for mod in modules:
        h.update(Path(mod.__file__).read_bytes())
    return h.hexdigest()


def library_path(prefix: str, key: str) -> Path:
    """Where the artefact ``prefix``-``key`` lives."""
    return cache_dir() / f"{prefix}-{key}.so"


def _digest(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _checksum_path(path: Path) -> Path:
    return path.with_name(path.name + ".sha256")


def store(built: Path, prefix: str, key: str) -> Path:
    """Put the library file ``built`` into the cache as ``prefix``-``key``: copied under a
    temporary name, renamed into place, then its checksum beside it the same way."""
    path = library_path(prefix, key)
    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    part = path.with_name(f".{path.name}.{os.getpid()}.part")
    part.write_bytes(built.read_bytes())
    digest = _digest(part)
    os.replace(part, path)
    side = _checksum_path(path)
    side_part = side.with_name(f".{side.name}.{os.getpid()}.part")
    side_part.write_text(digest + "\n")
    os.replace(side_part, side)
    return path


def load(prefix: str, key: str, names: list[str]) -> list[ca.Function] | None:
    """The functions ``names`` from the cached library, or None when it is not there — or is
    corrupt (no checksum, a wrong one, unloadable): then it is deleted, so it is built again."""
    path = library_path(prefix, key)
    if not path.is_file():
        return None
    side = _checksum_path(path)
    try:
        want = side.read_text().strip()
    except OSError:
        want = ""
    problem = None
    if want != _digest(path):
        problem = "its checksum is missing or does not match"
    else:
        try:
            return [ca.external(name, str(path)) for name in names]
        except RuntimeError as exc:
            problem = f"it does not load ({str(exc).splitlines()[0][:120]})"
    say_once(f"nlpik: the compiled artefact {path.name} is corrupt ({problem}): rebuilding it")
    for p in (path, side):
        p.unlink(missing_ok=True)
    return None


@dataclass(frozen=True)
class Entry:
    """One artefact in the cache: its file, size [bytes], time written, and its checksum:
    ``"ok"``, ``"missing"`` or ``"wrong"`` (the last two are rebuilt when next asked for)."""

    path: Path
    size: int
    mtime: float
    checksum: str

    @property
    def ok(self) -> bool:
        """Whether the checksum holds (the library is loaded as it is)."""
        return self.checksum == "ok"


def entries() -> list[Entry]:
    """Every artefact in the cache folder, oldest first."""
    folder = cache_dir()
    out = []
    for path in sorted(folder.glob("*.so")) if folder.is_dir() else []:
        side = _checksum_path(path)
        try:
            state = "ok" if side.read_text().strip() == _digest(path) else "wrong"
        except OSError:
            state = "missing"
        st = path.stat()
        size = st.st_size + (side.stat().st_size if side.exists() else 0)
        out.append(Entry(path, size, st.st_mtime, state))
    return sorted(out, key=lambda e: e.mtime)


def stale_parts(older_than: float = 3600.0) -> list[Path]:
    """Temporary files of builds that never finished, older than ``older_than`` seconds."""
    folder = cache_dir()
    now = time.time()
    if not folder.is_dir():
        return []
    return [
        p for p in folder.glob(".*.part") if p.is_file() and now - p.stat().st_mtime > older_than
    ]


def clear() -> tuple[int, int]:
    """Delete every artefact, checksum, lock and temporary file: (files removed, bytes freed)."""
    folder = cache_dir()
    count = freed = 0
    if not folder.is_dir():
        return 0, 0
    for p in [*folder.glob("*.so"), *folder.glob("*.sha256"), *folder.glob("*.lock")]:
        freed += p.stat().st_size
        p.unlink(missing_ok=True)
        count += 1
    for p in folder.glob(".*.part"):
        freed += p.stat().st_size
        p.unlink(missing_ok=True)
        count += 1
    return count, freed


def forget_warnings() -> None:
    """Let every message be said again (for tests)."""
    _warned.clear()
    _private.clear()


def say_once(msg: str, category=RuntimeWarning) -> None:
    """Say ``msg`` once per process: a warning and a log line."""
    if msg in _warned:
        return
    _warned.add(msg)
    log.warning(msg)
    warnings.warn(msg, category, stacklevel=3)


def warn_vm(why: str) -> None:
    """Say once per process that compiled code runs in CasADi's VM, and why."""
    say_once(f"nlpik: the compiled fast path runs in CasADi's VM, several times slower: {why}.")
