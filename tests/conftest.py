"""Suite-wide set-up: compiled modules are cached, for pytest and for the processes it starts.

The suite starts about 400 Python processes (daemons, world simulators, pacers, CLIs). A
host that sets PYTHONDONTWRITEBYTECODE (some CI images do) makes each of them compile every
project module it imports again: a quarter of a second of CPU more for each ``qbotd``
process (``qbotd simulate --help``, eight alternating pairs on the 2-core VM: 0.67-0.99 s
uncached against 0.49-0.76 s cached), and pytest rewrites every test module's asserts
again at each collection (9 of its 11 s). The cache is written next to the sources
(``__pycache__/``, ignored by git); nothing else changes.
"""

from __future__ import annotations

import os
import sys

import pytest

sys.dont_write_bytecode = False  # this process: pytest's rewritten test modules, the imports
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)  # every process the tests start


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """An ``alone`` test must also be ``timing``: the parallel part selects "not timing",
    so an ``alone`` test without it would run there, beside the workers, and again at the end."""
    stray = [item.nodeid for item in items if item.get_closest_marker("alone") and not item.get_closest_marker("timing")]
    if stray:
        raise pytest.UsageError(f"marked alone but not timing: {', '.join(stray)}")
