"""What ``qbotd compare`` simulates: the run's controller from its recording, the robot from
the model's rules; and recordings older than ``run/meta``."""

from __future__ import annotations

from pathlib import Path

import pytest

from qbotd.analysis.compare import compare_recording
from qbotd.analysis.compare_model import run_config, sim_model
from qbotd.config import Config, ConfigError, load_config
from qbotd.control import table_load as tableload
from qbotd.recording.bench import bench_ticks
from qbotd.recording.runmeta import run_metadata
from tests.recording.test_reader import raw_recording

TABLE = "builtin:circle_r0.5_T9"


def test_the_controller_is_the_runs_and_the_robot_the_ideal_one(
    caplog: pytest.LogCaptureFixture,
) -> None:
    config = Config().replace(run__v_correction=0.83, control__actuation_latency_s=0.05,
                              plant__forward_speed_scale=1.2, drive_sink="kobuki",
                              pose_source="natnet")  # fmt: skip
    meta = run_metadata(config, TABLE)
    table = tableload.open_gains(TABLE, Config(), ".")
    model = sim_model(meta, table, TABLE)
    assert model.config.run.v_correction == 0.83  # the corrections the run used
    assert model.config.control.actuation_latency_s == 0.05
    assert model.config.plant.forward_speed_scale == 1.0  # the world simulator's, not used
    on_plant = sim_model(run_metadata(config.replace(drive_sink="plant", pose_source="plant"),
                                      TABLE), table, TABLE)  # fmt: skip
    assert on_plant.config.plant.forward_speed_scale == 1.2  # the plant the run drove
    assert not [r for r in caplog.records if r.levelname == "WARNING"]  # every section read


def test_a_calibration_is_the_simulated_robot(tmp_path: Path) -> None:
    cal = tmp_path / "cal.toml"
    cal.write_text("[run]\nv_correction = 0.8\nomega_correction = 1.25\n"
                   "[control]\nactuation_latency_s = 0.03\n")  # fmt: skip
    table = tableload.open_gains(TABLE, Config(), ".")
    meta = run_metadata(Config(), TABLE)
    model = sim_model(meta, table, TABLE, load_config(cal))
    plant = model.config.plant
    assert plant.forward_speed_scale == pytest.approx(1.25)
    assert plant.omega_scale == pytest.approx(0.8)
    assert plant.actuation_latency_s == 0.03
    assert model.config.run.v_correction == 1.0  # the controller stays the run's
    cal.write_text("[plant]\nforward_speed_scale = 1.1\npose_noise_m = 0.002\n")
    plant = sim_model(meta, table, TABLE, load_config(cal)).config.plant
    assert plant.forward_speed_scale == 1.1 and plant.pose_noise_m == 0.002


def test_a_section_this_version_does_not_know_is_left_out() -> None:
    meta = run_metadata(Config().replace(run__v_correction=0.9), TABLE)
    meta["config"]["from_the_future"] = {"x": 1}
    assert run_config(meta).run.v_correction == 0.9
    assert run_config(None) == Config()


def test_recordings_before_run_meta_need_the_table(tmp_path: Path) -> None:
    old = raw_recording(tmp_path / "old.rrd", bench_ticks(900), state=False, extra=False)
    with pytest.raises(ConfigError, match="give --table"):
        compare_recording(old)
    cmp = compare_recording(old, table_spec=TABLE)
    assert cmp.simulation_summary.duration_s > 8.0
    assert cmp.experiment_summary.samples >= 890  # the ticks while the time grows
