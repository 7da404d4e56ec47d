"""Root of the test suite.  Its presence puts ``tests/`` on ``sys.path`` (pytest's default import
mode), so every test folder can import the shared ``finite_differences`` module; the small
built-in figures shared by several folders are built here once per session."""

from __future__ import annotations

import pytest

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
