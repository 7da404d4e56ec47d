"""Where the real robot models are: example-robot-data (a test dependency) installs URDFs and
meshes under ``site-packages/cmeel.prefix/share/example-robot-data/robots/``."""

from __future__ import annotations

import sysconfig
from pathlib import Path

import pytest

ROBOTS = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix/share/example-robot-data/robots"


def robot_urdf(relative: str) -> Path:
    """The path of ``relative`` (e.g. ``ur_description/urdf/ur5_robot.urdf``) under the robots
    folder; the test is skipped when example-robot-data is not installed."""
    path = ROBOTS / relative
    if not path.exists():
        pytest.skip(f"example-robot-data is not installed (no {path})")
    return path
