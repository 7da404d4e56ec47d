"""The real MJCF models the tests compare against MuJoCo: dm_control's suite and walkers and
gymnasium's MuJoCo assets, taken from their wheels.

Only the wheels' XML and mesh files are needed, so each wheel is fetched with
``pip download --no-deps`` (pinned versions) on first use and its model folders are unpacked into
the test environment (``sys.prefix/nlpik-test-models``); ``NLPIK_TEST_MODELS`` may name a folder
that already holds them.  A clean machine (CI) thus gets them through the registry the rest of the
install uses, without installing dm_control's or gymnasium's own dependencies.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

WHEELS = {
    "dm-control==1.0.54": ("dm_control/suite/", "dm_control/locomotion/walkers/assets/"),
    "gymnasium==1.4.0": ("gymnasium/envs/mujoco/assets/",),
}


def models_dir() -> Path:
    """The folder holding ``dm_control/...`` and ``gymnasium/...``, fetched if missing."""
    given = os.environ.get("NLPIK_TEST_MODELS")
    root = Path(given) if given else Path(sys.prefix) / "nlpik-test-models"
    for requirement, prefixes in WHEELS.items():
        if not all((root / p).is_dir() for p in prefixes):
            _fetch(requirement, prefixes, root)
    return root


def _fetch(requirement: str, prefixes: tuple[str, ...], root: Path) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(
            [sys.executable, "-m", "pip", "download", "--quiet", "--no-deps"]
            + ["--only-binary", ":all:", requirement, "-d", tmp],
            check=True,
        )
        (wheel,) = Path(tmp).glob("*.whl")
        unpacked = Path(tmp) / "unpacked"
        with zipfile.ZipFile(wheel) as z:
            z.extractall(unpacked, [n for n in z.namelist() if n.startswith(prefixes)])
        for p in prefixes:  # move each folder in whole, so a half-done fetch is never seen
            (root / p).parent.mkdir(parents=True, exist_ok=True)
            shutil.rmtree(root / p, ignore_errors=True)
            shutil.move(str(unpacked / p), str(root / p))
