"""The shipped tables load, match the README's commands, and rebuild to the same numbers."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import numpy as np
import pytest

from gains import load_table
from gains.cli import main

TABLES = Path(__file__).resolve().parents[2] / "gains" / "tables"
ROWS = re.findall(r"\| `(circle_[^`]+\.npz)` \|.*\| `(python -m gains build [^`]+)` \|", (TABLES / "README.md").read_text())


def test_readme_lists_every_shipped_table() -> None:
    assert sorted(name for name, _ in ROWS) == sorted(p.name for p in TABLES.glob("circle_*.npz") if not p.name.endswith(".nn.npz"))
    assert len(ROWS) == 5


@pytest.mark.parametrize(("name", "command"), ROWS, ids=[name for name, _ in ROWS])
def test_table_records_its_command(name: str, command: str) -> None:
    table = load_table(TABLES / name)
    assert table.meta["command"] == command
    laps = table.duration / table.reference.params()["period_s"]
    assert laps == pytest.approx(6 if "r0.2" in name else 3)


def test_rebuilding_the_default_table_gives_the_same_numbers(tmp_path: Path) -> None:
    name, command = next(row for row in ROWS if row[0] == "circle_r0.5_T9.npz")
    argv = shlex.split(command)[3:]
    out = tmp_path / name
    argv[argv.index("--out") + 1] = str(out)
    assert main(argv) == 0
    rebuilt, shipped = load_table(out), load_table(TABLES / name)
    for field in ("times", "gains", "gains_dot", "p"):
        np.testing.assert_allclose(getattr(rebuilt, field), getattr(shipped, field), rtol=0, atol=1e-12)


OTHER_ROWS = re.findall(r"\| `(figure8_[^`]+\.npz)` \|.*\| `(python -m gains build [^`]+)` \|", (TABLES / "README.md").read_text())


def test_the_figure_eight_records_its_command() -> None:
    assert [name for name, _ in OTHER_ROWS] == ["figure8_w0.8_T20.npz"]
    tables = sorted(p.name for p in TABLES.glob("figure8_*.npz") if not p.name.endswith(".nn.npz"))
    assert tables == ["figure8_w0.8_T20.npz"]
    name, command = OTHER_ROWS[0]
    table = load_table(TABLES / name)
    assert table.meta["command"] == command
    assert table.duration / table.reference.params()["period_s"] == pytest.approx(2)
