"""Build CasADi Functions into a shared library in the cache: code generation and the C compiler.

:func:`compile_functions` is the foreground build (the caller waits): ``casadi.CodeGenerator``
writes the C into a private temporary folder, the system C compiler builds it there, and
:func:`~nlpik.compiled.cache.store` puts the library into the cache under a temporary name and
renames it into place — a failed or killed build leaves nothing a later process loads.  Two
processes that build the same artefact at once both succeed (each renames its own complete
file; the contents are the same).  The compiler is ``$CC`` if set, else ``cc`` or ``gcc`` on the
PATH; with none, or when the build fails, the functions run in CasADi's virtual machine — the
same answers, slower — and a warning says so once per process.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

from nlpik.compiled import cache


def find_compiler() -> str | None:
    """The C compiler to use (``$CC``, else ``cc`` or ``gcc`` on the PATH), or None."""
    cc = os.environ.get("CC")
    if cc:
        return shutil.which(cc)
    return shutil.which("cc") or shutil.which("gcc")


def compile_functions(
    prefix: str, key: str, functions: list[ca.Function]
) -> tuple[list[ca.Function], bool]:
    """The cached compiled form of ``functions``, built now if missing.

    Returns (functions, compiled): the loaded library's functions and True, or the functions
    themselves (CasADi's virtual machine) and False when no C compiler works here.
    """
    names = [f.name() for f in functions]
    hit = cache.load(prefix, key, names)
    if hit is not None:
        return hit, True
    cc = find_compiler()
    if cc is None:
        cache.warn_vm("no C compiler found ($CC, cc, gcc); install gcc or set $CC for full speed")
        return functions, False
    try:
        with tempfile.TemporaryDirectory(prefix="nlpik-cg-") as tmp:
            stem = f"{prefix.replace('-', '_')}_{key}"
            gen = ca.CodeGenerator(stem + ".c", {"with_header": False})
            for f in functions:
                gen.add(f)
            gen.generate(tmp + os.sep)
            out = Path(tmp) / (stem + ".so")
            proc = subprocess.run(
                [cc, *cache.FLAGS, "-o", str(out), str(Path(tmp) / (stem + ".c")), "-lm"],
                capture_output=True,
                text=True,
            )
            if proc.returncode != 0:
                err = proc.stderr.strip()
                last = err.splitlines()[-1] if err else proc.returncode
                cache.warn_vm(f"{cc} failed ({last})")
                return functions, False
            cache.store(out, prefix, key)
    except OSError as exc:
        cache.warn_vm(f"cannot compile or write {cache.library_path(prefix, key)} ({exc})")
        return functions, False
    loaded = cache.load(prefix, key, names)
    if loaded is None:
        cache.warn_vm(f"cannot load {cache.library_path(prefix, key)}")
        return functions, False
    return loaded, True


def compile_serialized(prefix: str, key: str, blobs: list[str]) -> None:
    """Build Functions given as ``Function.serialize()`` strings (what a background builder
    runs for a Function made elsewhere, such as the judge's FK)."""
    compile_functions(prefix, key, [ca.Function.deserialize(b) for b in blobs])


def compiled_function(prefix: str, fn: ca.Function, *parts: str):
    """(``fn`` compiled from the cache or None, the background job building it or None):
    ``fn``'s own artefact ``prefix``-key, key from its serialised form and ``parts``."""
    from nlpik.compiled import background

    blob = fn.serialize()
    key = cache.artefact_key(blob, *parts)
    hit = cache.load(prefix, key, [fn.name()])
    if hit is not None:
        return hit[0], None
    job = background.request(
        prefix, key, "nlpik.compiled.build:compile_serialized", (prefix, key, [blob])
    )
    return None, job
