"""Root of the test suite.  Its presence puts ``tests/`` on ``sys.path`` (pytest's default import
mode), so every test folder can import the shared ``finite_differences`` module; the small
built-in figures shared by several folders are built here once per session.  Background builds
of compiled code are off in the suite (``$NLPIK_BUILD``)."""

from __future__ import annotations

import os

import pytest

# No background builds in the suite: a new structure runs in CasADi's VM (no compiler left running
# at the end, no wait); the tests of background builds switch them on themselves.
os.environ.setdefault("NLPIK_BUILD", "off")

from nlpik.compiled import background, cache
from nlpik.figure import chain, humanoid


@pytest.fixture(scope="session")
def chain5():
    """5 revolute joints (z, y, z, y, z), links 0.2 m along x, limits ±2.6 rad; sites
    base/mid/tip."""
    return chain(5)


@pytest.fixture(scope="session")
def chain7():
    return chain(7)


@pytest.fixture(scope="session")
def human():
    """The fixed-root humanoid, 50 DoF."""
    return humanoid()


@pytest.fixture()
def builds(tmp_path, monkeypatch):
    """Background builds switched on, into a private cache under ``tmp_path``; yields the folder
    the compiled artefacts go to, and ends every builder afterwards."""
    monkeypatch.setenv("NLPIK_CACHE_DIR", str(tmp_path))
    cache.forget_warnings()
    background.set_enabled(True)
    yield tmp_path / "compiled"
    background.end_all()
    background.set_enabled(None)
    cache.forget_warnings()
