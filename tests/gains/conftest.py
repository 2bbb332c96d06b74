"""Shared fixtures for the gains tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from gains import Circle, GainTable, build_table, save_table


@pytest.fixture(scope="session")
def default_table() -> GainTable:
    """The thesis's default case: r = 0.5 m, T = 9 s, 3 laps, dt = 0.01 s."""
    return build_table(Circle(0.5, 9.0), duration_s=27.0, dt_s=0.01)


@pytest.fixture
def table_file(tmp_path: Path, default_table: GainTable) -> Path:
    """The default table written to a file."""
    path = tmp_path / "circle.npz"
    save_table(default_table, path)
    return path
