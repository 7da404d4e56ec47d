"""What a command is asked to write, checked before any work and written whole.

:func:`check_output` refuses, before the first solve or frame, an output with a wrong format, in
a folder that does not exist (a default location is made), or in one that cannot be written.
:func:`write_outputs` writes every output in turn — each whole or not at all
(:func:`nlpik.files.atomic_path`) — and when one fails it still writes the others, then raises
one line naming what was not written and what was.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

from nlpik.errors import NlpikError


class OutputError(NlpikError, OSError):
    """An output that cannot be written (exit code 3)."""


def check_output(path, flag: str, suffixes=None, made: bool = False) -> Path:
    """``path`` if it can be written: a suffix of ``suffixes``, not a directory, in a writable
    folder that exists (``made``: a default location, created when missing).

    Raises:
        NlpikError: a wrong suffix (exit 2); OutputError: an unwritable place (exit 3).
    """
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{flag} {path}: is a directory; give a file name")
    if suffixes is not None and path.suffix.lower() not in suffixes:
        raise NlpikError(
            f"{flag} {path}: expected {' or '.join(suffixes)}; got {path.suffix or 'no suffix'!r}"
        )
    folder = path.parent
    if not folder.exists():
        if made:
            return path
        raise OutputError(f"{flag} {path}: the folder {folder} does not exist")
    if not folder.is_dir() or not os.access(folder, os.W_OK):
        raise OutputError(f"{flag} {path}: the folder {folder} cannot be written")
    return path


def check_output_dir(path, flag: str) -> Path:
    """A directory ``path`` that can be made and written: its nearest existing ancestor is a
    writable directory (and ``path`` itself, if it exists, is a directory)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{flag} {path}: is a file, not a directory")
    near = path
    while not near.exists():
        near = near.parent
    if not near.is_dir() or not os.access(near, os.W_OK):
        raise OutputError(f"{flag} {path}: {near} cannot be written")
    return path


def write_outputs(jobs: list[tuple[str, Callable[[], object]]]) -> list[str]:
    """Run each (label, write) in order; the labels written, or one error naming the failures.

    Every job runs even when an earlier one fails, so finished work is kept; the error (exit
    code 3 if a failure was the operating system's, else 2) says which were written.
    """
    written, failed = [], []
    for label, job in jobs:
        try:
            job()
            written.append(label)
        except (NlpikError, OSError) as exc:
            failed.append((label, exc))
    if failed:
        what = "; ".join(f"{label} not written: {exc}" for label, exc in failed)
        done = f"; written: {', '.join(written)}" if written else "; nothing was written"
        cls = OutputError if any(isinstance(e, OSError) for _, e in failed) else NlpikError
        raise cls(what + done)
    return written
