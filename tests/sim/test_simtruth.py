"""``qbotd sim``'s truth from the world's logs: run window, link latency, tick ring, files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from drivers.hal import Pose2D
from drivers.sim.tracklog import TrackLog, write_floats
from qbotd.control.table_source import open_table
from qbotd.runtime.records import Event
from qbotd.sim.world_truth import (
    RunWindow,
    TickLog,
    link_latency_s,
    read_floats,
    run_window,
    sent_commands,
    sim_truth,
)


def test_the_run_window_is_the_last_run_from_running_to_its_end() -> None:
    events = [
        Event("starting", 1.0, ""), Event("running", 1.5, ""), Event("stopped", 3.0, ""),
        Event("starting", 4.0, ""), Event("running", 4.2, ""), Event("finished", 31.21, ""),
    ]  # fmt: skip
    assert run_window(events, 27.0) == RunWindow(4.2, 31.2, True)  # clipped to the horizon
    assert run_window(events[:3], 27.0) == RunWindow(1.5, 3.0, False)
    assert run_window(events[:2], 27.0) == RunWindow(1.5, 28.5, False)  # no end seen
    assert run_window(events[:1], 27.0) is None


def ticks_and_pickups(n: int, phase_s: float, write_delay_s: float = 0.0, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Daemon ticks every 10 ms (with wake-up jitter) sending a new command each, and the
    firmware's reads every 20 ms, ``phase_s`` after a tick: each read takes the newest
    command already written (written ``write_delay_s`` after its tick's stamp)."""
    rng = np.random.default_rng(seed)
    stamps = 100.0 + 0.01 * np.arange(n) + rng.uniform(0.0, 2e-4, n)
    v = 0.3 + 0.001 * np.arange(n)  # every tick's command differs (1 mm/s steps)
    ticks = np.stack([stamps, v, np.full(n, 0.7)], axis=1)
    sent = sent_commands(ticks)
    reads = 100.0 + phase_s + 0.02 * np.arange(n // 2 - 1)
    taken = np.searchsorted(stamps + write_delay_s, reads, side="right") - 1
    pickups = np.stack([reads, sent[taken, 0], sent[taken, 1]], axis=1)
    return ticks, pickups


@pytest.mark.parametrize("phase_ms", [0.5, 3.0, 7.5, 9.5])
def test_the_link_latency_is_the_pickup_wait_plus_the_longer_hold(phase_ms: float) -> None:
    ticks, pickups = ticks_and_pickups(3000, phase_ms / 1000.0)
    window = RunWindow(101.0, 127.0, True)
    got = link_latency_s(pickups, ticks, window)
    # waited phase_ms less the jitter's mean (0.1 ms), plus (20 - 10) / 2 ms
    assert got == pytest.approx((phase_ms - 0.1) / 1000.0 + 0.005, abs=1e-4)
    assert link_latency_s(pickups[:1], ticks, window) is None


def test_a_command_not_yet_written_is_found_by_its_value() -> None:
    # read 0.5 ms after a tick whose write takes 1 ms: the previous tick's command is taken
    ticks, pickups = ticks_and_pickups(3000, 0.0005, write_delay_s=0.001)
    got = link_latency_s(pickups, ticks, RunWindow(101.0, 127.0, True))
    assert got == pytest.approx(0.0105 - 0.0001 + 0.005, abs=1e-4)  # a whole tick more


def test_a_plant_fed_through_such_a_link_lags_the_recorded_commands_by_that_much() -> None:
    # A ramp command, picked up every 20 ms 4 ms after a tick: the wheels' input equals
    # the recorded command (held from its stamp) delayed by the link's latency, on average.
    ticks, pickups = ticks_and_pickups(2000, 0.004)
    ticks[:, 0] = 100.0 + 0.01 * np.arange(2000)  # no jitter: the exact answer
    link_s = link_latency_s(pickups, ticks, RunWindow(101.0, 119.0, True))
    assert link_s is not None
    t = np.arange(101.0, 119.0, 1e-4)
    stamps, reads = ticks[:, 0], pickups[:, 0]
    applied = stamps[np.searchsorted(stamps, reads[np.searchsorted(reads, t, "right") - 1], "right") - 1]
    recorded = stamps[np.searchsorted(stamps, t - link_s, "right") - 1]  # u(t) = t, held
    assert float(np.mean(applied - recorded)) == pytest.approx(0.0, abs=1e-4)


def test_tick_log_keeps_the_newest_in_order() -> None:
    ticks = TickLog(4)
    for k in range(10):
        ticks.record_tick(type("Rec", (), {"stamp_s": float(k), "u": (0.1 * k, 1.0)})())
    assert ticks.rows()[:, 0].tolist() == [6.0, 7.0, 8.0, 9.0]
    assert ticks.rows()[:, 1].tolist() == pytest.approx([0.6, 0.7, 0.8, 0.9])
    few = TickLog(4)
    few.record_tick(type("Rec", (), {"stamp_s": 1.5, "u": (0.0, 0.0)})())
    assert few.rows()[:, 0].tolist() == [1.5]


def test_world_logs_read_back(tmp_path: Path) -> None:
    log = TrackLog(max_rows=3)
    for k in range(5):
        log.append(10.0 + k, Pose2D(0.1 * k, -0.2, math.pi))
    log.write(tmp_path / "truth.f64")
    rows = read_floats(tmp_path / "truth.f64", 4)
    assert rows.tolist() == [[10.0 + k, 0.1 * k, -0.2, math.pi] for k in range(3)]  # capped
    write_floats(tmp_path / "pickups.f64", [1.0, 250.0, 500.0, 2.5, 0.0, 32768.0])
    assert read_floats(tmp_path / "pickups.f64", 3).tolist() == [[1.0, 250.0, 500.0], [2.5, 0.0, 32768.0]]
    assert read_floats(tmp_path / "missing.f64", 4).shape == (0, 4)


def test_sim_truth_judges_the_window_against_the_tables_nominal() -> None:
    table = open_table("builtin:circle_r0.5_T9")
    t = np.arange(0.0, 30.0, 1.0 / 120.0)
    profile = table.reference.profile(np.minimum(t, table.duration))
    track = np.stack([1000.0 + t, profile.x_m, profile.y_m + 0.004, profile.theta_rad], axis=1)
    window = RunWindow(1000.0, 1000.0 + table.duration, True)
    ticks, pickups = ticks_and_pickups(2800, 0.003)
    ticks[:, 0] += 900.0 - 0.0001  # around the window, jitter's mean taken out
    pickups[:, 0] += 900.0
    truth = sim_truth(track, table, window, configured_latency_s=0.1, pickups=pickups, ticks=ticks)
    assert truth.truth_settle_time_s == 0.0  # 4 mm off: inside the band from the start
    assert truth.truth_max_position_error_m == pytest.approx(0.004)
    rms_m = math.hypot(truth.truth_rms_cross_track_m or 0.0, truth.truth_rms_along_track_m or 0.0)
    assert rms_m == pytest.approx(0.004)
    assert truth.truth_path_length_m == pytest.approx(3 * 2 * math.pi * 0.5, rel=1e-4)
    assert truth.effective_actuation_latency_s == pytest.approx(0.1 + 0.003 + 0.005)
