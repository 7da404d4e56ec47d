"""Compiled artefacts on disk, keyed by the problem's structure.

C code from ``casadi.CodeGenerator`` is built with the system C compiler into a shared library in
the user cache directory and loaded with ``casadi.external``.

The library's name is a hash of everything that decides its code (:func:`artefact_key`): the
serialised residual of the problem (figure, goal kinds and structure — targets and weights are
parameters, so they do not enter), the source of the modules that write the loop, the loop's
structural settings, the CasADi version and the compiler flags.  A second build of the same
structure — in this process or a later one — loads the library and compiles nothing; a changed
structure gets a new name and misses.

Where the directory is: ``$NLPIK_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/nlpik``, else
``~/.cache/nlpik`` (subdirectory ``compiled``).  The compiler is ``$CC`` if set, else ``cc`` or
``gcc`` on the PATH.  With no compiler, or when compiling fails, the functions run in CasADi's
virtual machine — correct, several times slower — and a warning says so once per process.
Libraries are written to a temporary name and renamed into place, so concurrent processes that
build the same artefact do not read a half-written file.
"""

from __future__ import annotations

import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca

log = logging.getLogger(__name__)

#: Compiler flags of the artefacts (part of their key).
FLAGS: tuple[str, ...] = ("-O2", "-fPIC", "-shared")
_warned: set[str] = set()


def cache_dir() -> Path:
    """The directory compiled artefacts are kept in (created when first written)."""
    root = os.environ.get("NLPIK_CACHE_DIR")
    if root:
        return Path(root) / "compiled"
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "nlpik" / "compiled"


def find_compiler() -> str | None:
    """The C compiler to use (``$CC``, else ``cc`` or ``gcc`` on the PATH), or None."""
    cc = os.environ.get("CC")
    if cc:
        return shutil.which(cc)
    return shutil.which("cc") or shutil.which("gcc")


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


def load(prefix: str, key: str, names: list[str]) -> list[ca.Function] | None:
    """The functions ``names`` from the cached library, or None when it is not there."""
    path = library_path(prefix, key)
    if not path.is_file():
        return None
    try:
        return [ca.external(name, str(path)) for name in names]
    except RuntimeError as exc:  # a damaged file: rebuild it
        log.warning("nlpik: ignoring unreadable compiled artefact %s (%s)", path, exc)
        return None


def compile_functions(
    prefix: str, key: str, functions: list[ca.Function]
) -> tuple[list[ca.Function], bool]:
    """The cached compiled form of ``functions``, built now if missing.

    Returns (functions, compiled): the loaded library's functions and True, or the functions
    themselves (CasADi's virtual machine) and False when no C compiler works here.
    """
    names = [f.name() for f in functions]
    hit = load(prefix, key, names)
    if hit is not None:
        return hit, True
    cc = find_compiler()
    if cc is None:
        warn_once("no C compiler found ($CC, cc, gcc); install gcc or set $CC for full speed")
        return functions, False
    path = library_path(prefix, key)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(prefix="nlpik-cg-") as tmp:
            stem = f"{prefix.replace('-', '_')}_{key}"
            gen = ca.CodeGenerator(stem + ".c", {"with_header": False})
            for f in functions:
                gen.add(f)
            gen.generate(tmp + os.sep)
            out = Path(tmp) / (stem + ".so")
            proc = subprocess.run(
                [cc, *FLAGS, "-o", str(out), str(Path(tmp) / (stem + ".c")), "-lm"],
                capture_output=True,
                text=True,
            )
            if proc.returncode != 0:
                err = proc.stderr.strip()
                last = err.splitlines()[-1] if err else proc.returncode
                warn_once(f"{cc} failed ({last})")
                return functions, False
            part = path.with_name(f".{path.name}.{os.getpid()}.part")
            shutil.copyfile(out, part)
            os.replace(part, path)
    except OSError as exc:
        warn_once(f"cannot compile or write {path} ({exc})")
        return functions, False
    loaded = load(prefix, key, names)
    if loaded is None:
        warn_once(f"cannot load {path}")
        return functions, False
    return loaded, True


def forget_warnings() -> None:
    """Let every reason be warned about again (for tests)."""
    _warned.clear()


def warn_once(why: str) -> None:
    """Say once per process (warning and log) that the fast path runs in the VM, and why."""
    if why in _warned:
        return
    _warned.add(why)
    msg = f"nlpik: the compiled fast path runs in CasADi's VM, several times slower: {why}."
    log.warning(msg)
    warnings.warn(msg, RuntimeWarning, stacklevel=3)
