"""The basin sweep (starts stepped as arrays) against ``qbotd simulate``, start by start.

Tolerance: the sweep evaluates K(t), x*(t), u*(t) with the table's own scalar functions
and repeats the law's and the plant's arithmetic in the same order, so its floats differ
from the daemon's only where numpy's sin/cos differ from math's (at most an ulp, in the
plant's step). A settle time moves only if an error sits within ~1e-15 of its threshold at
a tick, so settle times must agree to 1e-9 s (a tick is 0.01 s) and the fractions, which
are counts of ticks over counts of ticks, exactly (to 1e-12). Measured: bit for bit.

``qbotd simulate`` here is the law as it is on main (no pose filter, no latency
prediction: with no noise and no latency those are an identity).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from drivers.hal import Pose2D
from gains import GainTable
from qbotd.basin.batch import run_starts
from qbotd.basin.grid import make_grid, sweep_setup
from qbotd.basin.one_at_a_time import simulate_one
from qbotd.basin.sweep import sweep
from qbotd.config import Config, ConfigError, parse_config
from qbotd.sim.inprocess import simulate

TABLE = "builtin:circle_r0.5_T9"


def _agree(table: GainTable, config: Config, starts: np.ndarray) -> None:
    fast = run_starts(table, starts, sweep_setup(config, table, table_name=TABLE))
    for i, s in enumerate(starts.tolist()):
        slow = simulate_one(table, Pose2D(*s), config=config, table_name=TABLE)
        assert bool(fast.converged[i]) == slow.converged, s
        if slow.converged:
            assert slow.settle_time_s is not None
            assert abs(float(fast.settle_time_s[i]) - slow.settle_time_s) <= 1e-9, s
        else:
            assert math.isnan(fast.settle_time_s[i]), s
        assert abs(fast.reversing_fraction[i] - slow.reversing_fraction) <= 1e-12, s
        assert abs(fast.saturated_fraction[i] - slow.saturated_fraction) <= 1e-12, s
        assert int(fast.ticks[i]) == slow.ticks, s
        assert bool(fast.faulted[i]) == slow.faulted, s


def test_twenty_sampled_starts_agree_with_qbotd_simulate(table: GainTable) -> None:
    grid = make_grid((-1.0, 1.0), (-1.0, 1.0), (-math.pi, math.pi), 0.1, math.pi / 8)
    everything = grid.starts()
    assert len(everything) == 7056
    rng = np.random.default_rng(12)
    sampled = everything[rng.choice(len(everything), 20, replace=False)]
    sampled = np.vstack([sampled, [[-0.5, 0.0, -math.pi / 2], [-0.7, 0.0, math.pi / 2]]])
    fast = run_starts(table, sampled, sweep_setup(Config(), table, table_name=TABLE))
    for i, s in enumerate(sampled.tolist()):
        result = simulate(table, Pose2D(*s), check_gate=False)  # what `qbotd simulate` runs
        assert result.summary is not None
        settle = result.summary.settle_time_s
        assert bool(fast.converged[i]) == (result.mode == "finished" and settle is not None)
        if settle is not None:
            assert abs(float(fast.settle_time_s[i]) - settle) <= 1e-9, s
    # and the figures simulate does not print, from the same daemon loop with a tick output
    _agree(table, Config(), sampled)
    assert fast.reversing_fraction.max() > 0.02 and fast.saturated_fraction.max() > 0.02
    run5 = simulate_one(table, Pose2D(-0.5, 0.0, -math.pi / 2), table_name=TABLE)
    assert run5.settle_time_s == pytest.approx(8.31) and run5.reversing_fraction == 0.0
    wide = simulate_one(table, Pose2D(-0.7, 0.0, math.pi / 2), table_name=TABLE)
    assert wide.reversing_fraction == pytest.approx(0.0856, abs=1e-3)


@pytest.mark.parametrize(
    "plant",
    [
        {"actuation_latency_s": 0.2},  # whole steps; trajectory time starts on motion
        {"actuation_latency_s": 0.035},  # 3.5 steps: the command changes inside a step
        {"forward_speed_scale": 1.2, "omega_scale": 0.9},
        {"start_delay_s": 0.3},
        {"start_delay_s": 0.055, "actuation_latency_s": 0.1},
    ],
)
def test_plant_imperfections_agree_with_the_daemon(table: GainTable, plant: dict[str, float]) -> None:
    rng = np.random.default_rng(3)
    starts = np.vstack([rng.uniform([-1, -1, -math.pi], [1, 1, math.pi], (5, 3)), [[0.4, 0.0, math.pi / 2]]])
    # The sweep steps the law on the measured pose. The daemon's pose filter and latency
    # prediction run on its belief of the robot ([run] corrections, [control] latency):
    # with a plant that differs from that belief they are not an identity, so the daemon
    # is compared with both off here (with no imperfection they are: the test above).
    config = parse_config(
        {"plant": plant, "filter": {"enabled": False}, "control": {"latency_compensation": False}}
    )
    _agree(table, config, starts)


def test_geofence_and_max_duration_agree(table: GainTable) -> None:
    config = parse_config({"safety": {"geofence_m": [-1.05, 1.05, -1.05, 1.05]}, "run": {"max_duration_s": 6.0}})
    starts = np.array([[1.0, -1.0, -math.pi / 2], [0.9, -0.9, -1.2], [0.4, 0.0, math.pi / 2], [-0.5, 0.0, -math.pi / 2]])
    fast = run_starts(table, starts, sweep_setup(config, table))
    assert fast.faulted[:2].all() and not fast.faulted[2:].any()  # the corners leave the fence
    _agree(table, config, starts)


def test_results_do_not_depend_on_jobs_or_chunks(table: GainTable) -> None:
    grid = make_grid((-0.9, 0.9), (-0.3, 0.3), (-math.pi, math.pi), 0.3, math.pi / 4)
    setup = sweep_setup(Config(), table)
    seen: list[tuple[int, int]] = []
    one = sweep(table, grid, setup, jobs=1, progress=lambda d, n, _: seen.append((d, n)))
    two = sweep(table, grid, setup, jobs=2)
    assert two.jobs == 1 or two.jobs == 2
    for name, a in one.results().items():
        np.testing.assert_array_equal(a, two.results()[name], err_msg=name)
    whole = run_starts(table, grid.starts(), setup)
    np.testing.assert_array_equal(whole.settle_time_s, one.outcomes.settle_time_s)
    assert seen[-1] == (len(grid.starts()), len(grid.starts()))


def test_grid_axes() -> None:
    grid = make_grid((-1.0, 1.0), (-0.5, 0.5), (-math.pi, math.pi), 0.1, math.pi / 8)
    assert grid.shape == (21, 11, 16) and grid.theta_periodic
    assert grid.x_m[-1] == pytest.approx(1.0) and grid.theta_rad[-1] == pytest.approx(math.pi * 7 / 8)
    half = make_grid((0.0, 0.0), (0.0, 0.0), (0.0, math.pi), 1.0, math.pi / 2)
    assert half.shape == (1, 1, 3) and not half.theta_periodic
    with pytest.raises(ConfigError, match="--theta-range"):
        make_grid((0, 0), (0, 0), (-4.0, 4.0), 1.0, 0.5)
    with pytest.raises(ConfigError, match="--theta-step: 1 rad does not divide the whole turn"):
        make_grid((0, 0), (0, 0), (-math.pi, math.pi), 1.0, 1.0)


@pytest.mark.parametrize("plant", [{"pose_noise_m": 0.003}, {"drop_fraction": 0.1}, {"angle_noise_rad": 0.01}])
def test_unmodelled_imperfections_are_refused_by_key(table: GainTable, plant: dict[str, float]) -> None:
    key = next(iter(plant))
    with pytest.raises(ConfigError, match=f"plant.{key}: the basin sweep is deterministic"):
        sweep_setup(parse_config({"plant": plant}), table)


def test_the_acceptance_sweep_and_its_figures(table: GainTable, tmp_path: Path) -> None:
    """The issue's sweep in two spawned workers: the figures deploy/BASIN.md reports."""
    from qbotd.basin.report import basin_report

    report = basin_report(
        table, Config(), table_name=TABLE, ranges=((-1.0, 1.0), (-1.0, 1.0), (-math.pi, math.pi)),
        steps=(0.1, math.pi / 8), dt_s=0.01, jobs=2, prefix=str(tmp_path / "c05"),
    )  # fmt: skip
    assert report["starts"] == 7056 and report["jobs"] == 2
    assert report["converged"] == 7047  # the 9 others leave the 2.5 m geofence from a corner
    assert report["admitted"] == 1956
    assert report["ellipse"] == {"admitted": 1680, "reversing": 768, "saturated": 52, "refused_by_region": 820}
    assert report["settle_time_s_max"] == pytest.approx(19.16)
    # a sanity bound only (measured 3 to 21 s on the shared 2-core machine; target 60 s)
    assert report["elapsed_s"] < 300.0


@pytest.mark.parametrize(("name", "x_range"), [(TABLE, (0.2, 0.8)), ("builtin:circle_r0.2_T3.6", (-0.1, 0.5))])
@pytest.mark.parametrize("latency_s", [0.0, 0.2])
def test_near_the_start_every_start_converges(name: str, x_range: tuple[float, float], latency_s: float) -> None:
    """The issue's finding on this grid: +-0.3 m around x*(0), every heading at pi/8."""
    from qbotd.control.table_source import open_table

    table = open_table(name)
    grid = make_grid(x_range, (-0.3, 0.3), (-math.pi, math.pi), 0.1, math.pi / 8)
    config = parse_config({"plant": {"actuation_latency_s": latency_s}})
    result = sweep(table, grid, sweep_setup(config, table, table_name=name))
    assert len(grid.starts()) == 784 and result.outcomes.converged.all()
