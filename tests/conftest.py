"""Fixtures shared by the test modules.

``default_run(name)`` runs experiment ``name`` with its default configuration once per test
session, whichever module asks first; the other modules get the same result object (results
are frozen: tests read them, never change them).
"""

from __future__ import annotations

from collections.abc import Callable

import pytest

from ppp_pin import experiments


@pytest.fixture(scope="session")
def default_run() -> Callable[[str], experiments.ExperimentResult]:
    """``default_run(name)``: experiment ``name``'s default run, computed once per session."""
    cache: dict[str, experiments.ExperimentResult] = {}

    def run(name: str) -> experiments.ExperimentResult:
        if name not in cache:
            cache[name] = experiments.run(name)
        return cache[name]

    return run
