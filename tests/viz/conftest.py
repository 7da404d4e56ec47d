"""The rendering tests skip when this machine cannot render off screen."""

from __future__ import annotations

import pytest

from nlpik.viz.backend import rendering_problem


@pytest.fixture(autouse=True)
def _needs_rendering():
    problem = rendering_problem()
    if problem:
        pytest.skip(f"off-screen rendering unavailable: {problem}")
