"""The pose filter: noise rejection and no lag on a moving robot (random noise, injected
glitches, a known actuation latency), and every [filter] key's effect."""

from __future__ import annotations

import dataclasses
import math
import random

import pytest

from drivers.hal import Pose2D, PoseSample
from drivers.plant_driver import PlantPoseSource
from gains import GainTable
from qbotd.bench.filter import filter_figures
from qbotd.config import Config, ConfigError, FilterSection, parse_config
from qbotd.control.command_history import CommandHistory
from qbotd.control.estimate import PoseEstimator
from qbotd.control.pose_filter import PoseFilter
from tests.daemon.conftest import Rig


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_filter_rejects_noise_and_glitches_without_lag(seed: int) -> None:
    f = filter_figures(noise_m=0.001, noise_rad=0.0087, glitch_every=100, seed=seed)
    print(f)
    # measured (seed 1): position 1.41 -> 0.45 mm RMS, heading 8.6 -> 1.4 mrad, lag 0.02 ms;
    # the exponential average with the same gain lags 49 ms and carries the glitches
    assert f.position_rms_m < 0.4 * f.raw_position_rms_m
    assert f.angle_rms_rad < 0.25 * f.raw_angle_rms_rad
    assert abs(f.lag_s) < 0.002
    assert f.ema_lag_s > 0.03 and f.ema_position_rms_m > 5 * f.position_rms_m
    assert f.glitches_skipped == f.glitches_injected == 60
    assert f.max_position_error_m < 0.003  # a 0.2 m glitch never reaches the estimate


def test_a_wrong_model_leaves_a_small_lag() -> None:
    # the robot 1.2x faster than the model believes (an uncalibrated speed): 7.6 ms measured
    f = filter_figures(speed_scale=1.2)
    assert 0.0 < f.lag_s < 0.02 and f.max_position_error_m < 0.01


def _track(section: FilterSection, frames: list[tuple[float, float, float]]) -> list[tuple[float, float, float]]:
    """Frames of a robot standing still (no commands), one per 10 ms; the estimates."""
    filt = PoseFilter(section, CommandHistory(16))
    out = []
    for k, (x, y, th) in enumerate(frames):
        filt.update(x, y, th, 0.01 * k)
        out.append((filt.x_m, filt.y_m, filt.theta_rad))
    return out


def _noise_rms(section: FilterSection, *, angle: bool = False) -> float:
    rng = random.Random(5)
    frames = [(rng.gauss(0, 0.001), rng.gauss(0, 0.001), rng.gauss(0, 0.01)) for _ in range(2000)]
    est = _track(section, frames)[200:]
    i = 2 if angle else 0
    return math.sqrt(sum(e[i] ** 2 for e in est) / len(est))


def test_the_noise_and_model_keys_set_how_much_is_smoothed() -> None:
    base = FilterSection()
    raw = _noise_rms(dataclasses.replace(base, enabled=False))
    assert raw == pytest.approx(0.001, rel=0.1)  # disabled: the raw frames
    assert _noise_rms(base) < 0.5 * raw
    # trusting the frames less (more noise) or the model more (less error) smooths more
    assert _noise_rms(dataclasses.replace(base, position_noise_m=0.004)) < _noise_rms(base)
    assert _noise_rms(dataclasses.replace(base, model_speed_error_mps=0.2)) > _noise_rms(base)
    a = _noise_rms(base, angle=True)
    assert _noise_rms(dataclasses.replace(base, angle_noise_rad=0.02), angle=True) < a
    assert _noise_rms(dataclasses.replace(base, model_turn_error_radps=0.5), angle=True) > a


def test_the_glitch_keys_set_what_is_skipped_and_for_how_long() -> None:
    still = [(0.0, 0.0, 0.0)] * 20
    jump = still[:10] + [(0.03, 0.0, 0.0)] * 10  # the robot moved 3 cm (or a glitch)
    base = FilterSection()
    est = _track(base, jump)  # 3 cm is under the 5 cm limit: followed at once, in part
    assert est[10][0] > 0.0
    tight = dataclasses.replace(base, glitch_position_m=0.02, glitch_frames=3)
    est = _track(tight, jump)
    assert [e[0] for e in est[10:13]] == [0.0, 0.0, 0.0]  # three frames skipped
    assert est[13][0] == 0.03  # the fourth disagreeing frame is believed
    never = dataclasses.replace(tight, glitch_frames=0)
    assert _track(never, jump)[10][0] == 0.03  # no frame skipped: believed at once
    turn = still[:10] + [(0.0, 0.0, 0.1)] * 10
    assert _track(base, turn)[10][2] > 0.0
    assert _track(dataclasses.replace(base, glitch_angle_rad=0.05), turn)[10][2] == 0.0


@pytest.mark.parametrize(
    ("section", "message"),
    [
        ({"position_noise_m": 0.0}, "filter.position_noise_m"),
        ({"angle_noise_rad": -1.0}, "filter.angle_noise_rad"),
        ({"model_speed_error_mps": 0.0}, "filter.model_speed_error_mps"),
        ({"model_turn_error_radps": 11.0}, "filter.model_turn_error_radps"),
        ({"glitch_position_m": 0.0}, "filter.glitch_position_m"),
        ({"glitch_angle_rad": 7.0}, "filter.glitch_angle_rad"),
        ({"glitch_frames": -1}, "filter.glitch_frames"),
        ({"enabled": "yes"}, "filter.enabled"),
    ],
)
def test_bad_filter_values_name_the_key(section: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message.replace(".", r"\.")):
        parse_config({"filter": section})


def test_in_the_daemon_noise_is_filtered_and_the_raw_pose_recorded(table: GainTable) -> None:
    results = {}
    for enabled in (True, False):
        rig = Rig(table, filter__enabled=enabled, filter__angle_noise_rad=0.0087)
        rig.pose = PlantPoseSource(rig.plant, noise_m=0.001, noise_rad=0.0087, seed=4, clock=rig.clock)
        rig.daemon.pose_source = rig.pose
        rig.start()
        rig.run_until_end()
        ticks = [t for t in rig.capture.ticks if t.mode == "running" and t.t_s > 10.0]
        heading = [t.error[2] for t in ticks]
        raw = [t.pose_measured[2] - t.nominal[2] for t in ticks]
        results[enabled] = (max(map(abs, heading)), max(map(abs, raw)), rig.daemon.summary)
    print(results)
    on, off = results[True], results[False]
    # the raw frames exceed the 0.02 rad settle band now and then; the estimate does not
    assert on[1] > 0.02 and off[0] > 0.02
    assert on[0] < 0.01
    assert on[2] is not None and on[2].settle_time_s is not None and on[2].settle_time_s < 4.0
    assert off[2] is not None and (off[2].settle_time_s is None or off[2].settle_time_s > 10.0)


def test_a_frame_seen_on_two_ticks_is_fused_once() -> None:
    est = PoseEstimator(Config())
    still = PoseSample(Pose2D(0.0, 0.0, 0.0), 0.0, 0.0)
    off = PoseSample(Pose2D(0.001, 0.0, 0.0), 0.01, 0.01)
    est.update(still, None, 0.0)
    once = est.update(off, None, 0.01).pose[0]
    again = est.update(off, None, 0.02).pose[0]  # the same frame: no second pull
    assert 0.0 < once < 0.001 and again == once
    assert est.update(off, None, 0.02).measured == (0.001, 0.0, 0.0)


def _gap_error(table: GainTable, model_coast_s: float) -> float:
    """Largest |pose - truth| while the mocap is lost for 0.15 s, on a robot 1.2x faster
    than the model believes (which its odometry measures and the model does not)."""
    from drivers.plant import PlantParams

    rig = Rig(table, plant=PlantParams(forward_speed_scale=1.2), filter__model_coast_s=model_coast_s)
    rig.start()
    rig.step(300)
    rig.pose.blind_until_s = rig.now_s + 0.15
    worst = 0.0
    for _ in range(15):
        truth = rig.plant.state().pose
        rig.step()
        rec = rig.capture.ticks[-1]
        assert math.isnan(rec.pose_measured[0])
        worst = max(worst, math.hypot(rec.pose[0] - truth.x_m, rec.pose[1] - truth.y_m))
    return worst


def test_model_coast_s_chooses_the_model_or_the_odometry_for_a_gap(table: GainTable) -> None:
    by_model, by_odometry = _gap_error(table, 0.2), _gap_error(table, 0.0)
    print(by_model, by_odometry)
    # the model bridges the gap from the filter's estimate (here with its 20 % speed error);
    # the odometry measures the wheels (and on a stalled host is as late as the mocap)
    assert by_odometry < 0.001 < by_model < 0.02
    with pytest.raises(ConfigError, match=r"filter\.model_coast_s"):
        parse_config({"filter": {"model_coast_s": 2.0}})
