"""The daemon's start gate loaded with a measured start region ([start_gate] kind = "region").

The region is measured here with the same code as ``qbotd basin`` over a small window of
circle_r0.5_T9 holding both of the issue's starts (x -0.8..-0.4, y -0.1..0.1, every
heading at pi/8: 240 starts, under a second). Starts go through the daemon (``simulate``
with the gate on, which runs Daemon.apply_now(start) and then the run).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from drivers.hal import Pose2D
from gains import GainTable
from qbotd.basin.report import basin_report
from qbotd.config import Config, ConfigError, load_config
from qbotd.control.start_region import load_region
from qbotd.control.table_source import open_table
from qbotd.sim.inprocess import simulate
from tests.daemon.conftest import Rig

TABLE = "builtin:circle_r0.5_T9"
RUN5 = Pose2D(-0.5, 0.0, -math.pi / 2)  # the thesis's run 5: converges in 8.3 s
WIDE = Pose2D(-0.7, 0.0, math.pi / 2)  # inside the ellipse, reverses on 8.6 % of ticks
SATURATING = Pose2D(-0.6, -0.1, -math.pi / 2)  # no reversing, 2.3 % at the wheel limit
BETWEEN = Pose2D(-0.52, 0.03, -math.pi / 2 + 0.05)  # nearest grid point: run 5


def _measure(table: GainTable, name: str, prefix: Path, x: tuple[float, float], y: tuple[float, float]) -> Path:
    basin_report(
        table, Config(), table_name=name, ranges=(x, y, (-math.pi, math.pi)), steps=(0.1, math.pi / 8),
        dt_s=0.01, jobs=1, prefix=str(prefix),
    )  # fmt: skip
    return prefix.with_name(prefix.name + ".npz")


@pytest.fixture(scope="module")
def region_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("region")
    _measure(open_table(TABLE), TABLE, d / "circle", (-0.8, -0.4), (-0.1, 0.1))
    small = "builtin:circle_r0.2_T3.6"
    _measure(open_table(small), small, d / "other", (0.1, 0.2), (0.0, 0.0))
    return d


def _config(d: Path, **gate: object) -> Config:
    lines = ["[start_gate]"] + [f"{k} = {v!r}".replace("'", '"') for k, v in gate.items()]
    path = d / "qbotd.toml"
    path.write_text("\n".join(lines) + "\n")
    return load_config(path)


def _start(table: GainTable, config: Config, pose: Pose2D) -> str | None:
    result = simulate(table, pose, config=config)
    if result.refused is None:
        assert result.mode == "finished"
    return result.refused


def test_the_default_criterion_admits_run_5_and_refuses_the_reversing_start(table: GainTable, region_dir: Path) -> None:
    config = _config(region_dir, kind="region", region="circle.npz")  # relative to the config
    assert Path(config.start_gate.region) == region_dir / "circle.npz"
    assert _start(table, config, RUN5) is None
    result = simulate(table, RUN5, config=config)
    assert result.summary is not None and result.summary.settle_time_s == pytest.approx(8.31)
    refused = _start(table, config, WIDE)
    assert refused is not None
    assert "outside the measured start region (circle.npz)" in refused
    assert "reverses on 8.6 % of ticks (start_gate.max_reversing_fraction = 0.02)" in refused
    # today's ellipse does the opposite
    ellipse = Config()
    assert _start(table, ellipse, WIDE) is None
    assert "beyond the 3.142 rad allowed" in (_start(table, ellipse, RUN5) or "")


def test_every_criterion_key_has_an_effect(table: GainTable, region_dir: Path) -> None:
    assert _start(table, _config(region_dir, kind="region", region="circle.npz", max_reversing_fraction=0.1), WIDE) is None
    late = _start(table, _config(region_dir, kind="region", region="circle.npz", max_settle_s=8.0), RUN5)
    assert late is not None and "settles in 8.31 s (start_gate.max_settle_s = 8)" in late
    assert _start(table, _config(region_dir, kind="region", region="circle.npz"), SATURATING) is None
    tight = _config(region_dir, kind="region", region="circle.npz", max_saturated_fraction=0.01)
    sat = _start(table, tight, SATURATING)
    assert sat is not None and "start_gate.max_saturated_fraction = 0.01" in sat


def test_region_lookup_nearest_or_every_corner(table: GainTable, region_dir: Path) -> None:
    nearest = _config(region_dir, kind="region", region="circle.npz")
    assert nearest.start_gate.region_lookup == "nearest"
    assert _start(table, nearest, BETWEEN) is None
    cell = _start(table, _config(region_dir, kind="region", region="circle.npz", region_lookup="cell"), BETWEEN)
    assert cell is not None and "outside the measured start region (circle.npz): from grid point" in cell
    region = load_region(region_dir / "circle.npz")
    assert region.neighbours((RUN5.x_m, RUN5.y_m, RUN5.theta_rad), nearest=False) == [(3, 1, 4)]
    assert len(region.neighbours((-0.52, 0.03, -1.5), nearest=False) or []) == 8
    # headings wrap: pi and -pi are one grid column
    assert region.neighbours((-0.5, 0.0, math.pi)) == region.neighbours((-0.5, 0.0, -math.pi))


def test_a_start_outside_the_grid_is_refused(table: GainTable, region_dir: Path) -> None:
    config = _config(region_dir, kind="region", region="circle.npz")
    refused = _start(table, config, Pose2D(0.4, 0.0, math.pi / 2))
    assert refused is not None and "outside the measured start region's grid" in refused


def test_the_region_of_another_table_refuses_every_start(table: GainTable, region_dir: Path) -> None:
    config = _config(region_dir, kind="region", region="other.npz")
    refused = _start(table, config, RUN5)
    assert refused is not None
    assert refused.startswith("refused: start_gate.region: ") and "builtin:circle_r0.2_T3.6" in refused
    assert "\n" not in refused


@pytest.mark.parametrize(
    ("gate", "message"),
    [
        ({"kind": "region"}, "start_gate.region: kind = 'region' needs the file"),
        ({"kind": "region", "region": "missing.npz"}, "start_gate.region: no such file"),
        ({"kind": "region", "region": "junk.npz"}, "start_gate.region: "),
        ({"kind": "region", "region": "plain.npz"}, "is not a start-region file (format"),
        ({"kind": "disc"}, "start_gate.kind: must be 'ellipse', 'region' or 'none'"),
        ({"region_lookup": "all"}, "start_gate.region_lookup: must be 'nearest' or 'cell'"),
        ({"max_settle_s": 0.0}, "start_gate.max_settle_s: must be > 0"),
        ({"max_reversing_fraction": 1.5}, "start_gate.max_reversing_fraction: must be in [0, 1]"),
        ({"max_saturated_fraction": -0.1}, "start_gate.max_saturated_fraction: must be in [0, 1]"),
    ],
)
def test_bad_regions_are_one_line_errors_naming_the_key(tmp_path: Path, gate: dict[str, object], message: str) -> None:
    (tmp_path / "junk.npz").write_bytes(b"not a zip file at all")
    np.savez(tmp_path / "plain.npz", x=np.zeros(3))
    with pytest.raises(ConfigError) as error:
        _config(tmp_path, **gate)
    assert message in str(error.value) and "\n" not in str(error.value)


def test_the_daemon_emits_the_refusal_and_runs_the_admitted_start(table: GainTable, region_dir: Path) -> None:
    region = str(region_dir / "circle.npz")
    wide = Rig(table, x0=WIDE, start_gate__kind="region", start_gate__region=region)
    refused = wide.start()
    assert refused is not None and refused.startswith("refused: start (-0.700, 0.000, 1.571)")
    assert wide.daemon.mode.value == "idle"
    assert [e.detail for e in wide.capture.events if e.kind == "start_refused"] == [refused.removeprefix("refused: ")]
    run5 = Rig(table, x0=RUN5, start_gate__kind="region", start_gate__region=region)
    assert run5.start() is None
    run5.run_until_end()
    assert run5.daemon.mode.value == "finished"
    assert run5.daemon.summary is not None and run5.daemon.summary.settle_time_s is not None
