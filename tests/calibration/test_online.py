"""The online speed estimator: off by default, bounded, every key with an effect, and its
effect on a robot 1.2x fast with no calibration (in-process, truth cross-track)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivers.hal import Pose2D
from qbotd.config import Config, ConfigError, parse_config
from qbotd.runtime.daemon import Daemon
from tests.calibration.support import record_run

FAST: dict[str, object] = {"forward_speed_scale": 1.2, "pose_noise_m": 0.001, "seed": 2}


def cross_track_m(truth: list[Pose2D], after_s: float = 9.0) -> float:
    """RMS of |p| - 0.5 on the default circle after ``after_s`` (one lap), truth pose."""
    radius = np.hypot([p.x_m for p in truth], [p.y_m for p in truth])[int(after_s / 0.01):]
    return float(np.sqrt(np.mean((radius - 0.5) ** 2)))


def run(
    online: dict[str, object] | None, plant: dict[str, object] = FAST
) -> tuple[float, np.ndarray, Daemon]:
    """One default-circle run; returns the truth cross-track and the v_correction per tick."""
    data: dict[str, object] = {"plant": plant}
    if online is not None:
        data["online_calibration"] = {"enabled": True, **online}
    corrections: list[float] = []

    def watch(daemon: Daemon) -> None:
        corrections.append(daemon.params.v_correction)

    daemon, _, truth = record_run(None, parse_config(data), angle_noise_rad=0.0087, watch=watch)
    assert daemon.mode.value == "finished"
    return cross_track_m(truth), np.array(corrections), daemon


def test_off_by_default() -> None:
    assert Config().online_calibration.enabled is False
    _, corrections, daemon = run(None)
    assert daemon._online is None and set(corrections) == {1.0}


def test_it_corrects_a_fast_robot_and_restores_the_correction_after() -> None:
    """Measured (seed 2, 1 mm + 0.5 degree noise): 47.5 mm RMS cross-track without it,
    0.3 mm with it; the correction settles on 1/1.2 within 2 % in about 2 s."""
    without, _, _ = run(None)
    with_it, corrections, daemon = run({})
    print(f"online estimator: cross-track RMS {1e3 * without:.1f} mm off, {1e3 * with_it:.2f} mm on")
    assert without > 0.04 and with_it < 0.002
    assert corrections[1500:-2] == pytest.approx(1 / 1.2, rel=0.02)  # after 15 s
    assert daemon.params.v_correction == 1.0  # the end of the run restored the configured one
    assert daemon._online is not None and daemon._online.last_run_scale == pytest.approx(1.2, rel=0.01)


def test_max_change_bounds_it() -> None:
    _, corrections, _ = run({"max_change": 0.05})
    assert corrections.min() == pytest.approx(0.95) and corrections.max() <= 1.0


def first_change_s(corrections: np.ndarray) -> float:
    moved = np.flatnonzero(corrections != corrections[0])
    return math.inf if len(moved) == 0 else float(moved[0]) * 0.01


def test_every_key_has_an_effect() -> None:
    """min_travel_m delays the first change; time_constant_s smooths the estimate (the
    correction's spread over the last 12 s); window_s sets how often it is updated."""
    early, late = run({"min_travel_m": 0.3})[1], run({"min_travel_m": 3.0})[1]
    assert first_change_s(early) < 2.0 < 6.0 < first_change_s(late) < 12.0
    short, long = run({"time_constant_s": 0.5})[1], run({"time_constant_s": 20.0})[1]
    assert np.std(long[1500:-2]) < 0.5 * np.std(short[1500:-2])
    changes = [int(np.count_nonzero(np.diff(run({"window_s": w})[1]))) for w in (0.1, 1.0)]
    assert changes[0] > 5 * changes[1] > 0


def test_a_perfect_robot_stays_put() -> None:
    cross, corrections, _ = run({}, {"pose_noise_m": 0.001, "seed": 2})
    assert np.abs(corrections - 1.0).max() < 0.01 and cross < 0.001


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"window_s": 0.0}, "online_calibration.window_s"),
        ({"time_constant_s": 0.1}, "online_calibration.time_constant_s"),
        ({"min_travel_m": 0.0}, "online_calibration.min_travel_m"),
        ({"max_change": 1.0}, "online_calibration.max_change"),
    ],
)
def test_bad_values_name_the_key(values: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse_config({"online_calibration": values})
