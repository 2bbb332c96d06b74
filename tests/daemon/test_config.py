"""Configuration: the shipped examples, every field documented, and every kind of bad input."""

from __future__ import annotations

import dataclasses
import random
import re
import tomllib
from pathlib import Path

import pytest

from qbotd.config import Config, ConfigError, load_config, parse_config

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"
EXAMPLES = ["qbotd.toml", "hil.toml", "sim.toml"]


@pytest.mark.parametrize("name", EXAMPLES)
def test_examples_load(name: str) -> None:
    config = load_config(DEPLOY / name)
    assert config.daemon.rate_hz == 100.0


def test_examples_choose_the_right_drivers() -> None:
    assert (load_config(DEPLOY / "qbotd.toml").pose_source, load_config(DEPLOY / "qbotd.toml").drive_sink) == ("natnet", "kobuki")
    assert load_config(DEPLOY / "hil.toml").kobuki.port.startswith("/tmp/")
    assert load_config(DEPLOY / "sim.toml").drive_sink == "plant"


@pytest.mark.parametrize("name", EXAMPLES)
def test_every_key_in_the_examples_is_commented(name: str) -> None:
    lines = (DEPLOY / name).read_text().splitlines()
    for i, line in enumerate(lines):
        if re.match(r"^[a-z_]+ = ", line):
            j = i - 1
            while j >= 0 and re.match(r"^[a-z_]+ = ", lines[j]):
                j -= 1  # a group of keys under one comment
            assert j >= 0 and lines[j].startswith("#"), f"{name}:{i + 1} {line!r} has no comment"


def test_the_real_robot_example_shows_every_field() -> None:
    data = tomllib.loads((DEPLOY / "qbotd.toml").read_text())
    for f in dataclasses.fields(Config):
        if f.name in ("base_dir", "driver_sections"):
            continue
        assert f.name in data, f.name
        value = getattr(Config(), f.name)
        if dataclasses.is_dataclass(value):
            missing = {g.name for g in dataclasses.fields(value)} - set(data[f.name])
            assert not missing, f"[{f.name}] lacks {sorted(missing)}"


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"safety": {"mocap_timout_s": 1.0}}, "safety.mocap_timout_s: unknown key"),
        ({"bogus": 1}, "bogus: unknown key"),
        ({"daemon": {"rate_hz": "fast"}}, "daemon.rate_hz: must be a number"),
        ({"daemon": {"rate_hz": 5000.0}}, "daemon.rate_hz: must be in (0, 1000]"),
        ({"daemon": {"rate_hz": True}}, "daemon.rate_hz: must be a number"),
        ({"daemon": {"overrun_streak": 1.5}}, "daemon.overrun_streak: must be int"),
        ({"run": {"start_on": "whenever"}}, "run.start_on"),
        ({"run": {"v_correction": -1.0}}, "run.v_correction"),
        ({"safety": {"geofence_m": [1, 0, 0, 1]}}, "safety.geofence_m"),
        ({"safety": {"geofence_m": [0, 1, 0]}}, "must have 4 items"),
        ({"safety": "yes"}, "safety: must be a table"),
        ({"pose_source": "natnet", "drive_sink": "plant"}, "drivers.pose"),
        ({"pose_source": "gps"}, "pose_source"),
        ({"natnet": {"command_port": 70000}}, "natnet.command_port"),
        ({"telemetry": {"listen": ["localhost"]}}, "not a zenoh endpoint"),
        ({"kobuki": {"watchdog_s": 2.0}}, "kobuki.watchdog_s"),
        ({"gains": {"source": "nn"}}, "gains.source: must be 'table' or 'network', got 'nn'"),
        ({"gains": {"network": "  "}}, "gains.network"),
        ({"gains": {"network": 3}}, "gains.network: must be str"),
    ],
)
def test_bad_values_name_the_key(data: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_config(data)
    assert message in str(info.value)


def test_file_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no such configuration file"):
        load_config(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[daemon\nrate_hz = 1")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(bad)
    bad.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ConfigError):
        load_config(bad)


def test_paths_are_relative_to_the_config_file(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text('[recording]\ndirectory = "recs"\n')
    config = load_config(path)
    assert config.resolve(config.recording.directory) == tmp_path / "recs"


def test_fuzzed_configs_give_config_errors_only() -> None:
    rng = random.Random(7)
    base = tomllib.loads((DEPLOY / "qbotd.toml").read_text())
    values: list[object] = [0, -1, 1.5, float("nan"), float("inf"), "x", "", True, [], [1, 2], {"a": 1}, 10**9]
    for _ in range(1000):
        data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
        section = rng.choice(list(data))
        if isinstance(data[section], dict) and data[section]:
            key = rng.choice(list(data[section]))
            data[section][key] = rng.choice(values)
        else:
            data[section] = rng.choice(values)
        try:
            parse_config(data)
        except ConfigError:
            pass


BAD_ROBOT_IDS = ["a" * 300, "a" * 65, "robôt", "", "a/b", "a*", "a$b", "a#b", "a?b", "-lead", ".lead", "a b", "qbot\n", "@qbot"]
GOOD_ROBOT_IDS = ["qbot", "q-2", "lab.qbot_7", "A", "a" * 64]


@pytest.mark.parametrize("robot_id", BAD_ROBOT_IDS, ids=lambda v: repr(v[:12]) + f"({len(v)})")
def test_robot_id_must_be_one_zenoh_key_chunk(robot_id: str) -> None:
    with pytest.raises(ConfigError, match=r"^daemon\.robot_id: must be 1-64 ASCII letters") as info:
        parse_config({"daemon": {"robot_id": robot_id}})
    assert "\n" not in str(info.value) and len(str(info.value)) < 250


def test_config_and_telemetry_accept_the_same_robot_ids() -> None:
    from qbotd.telemetry.errors import TelemetryConfigError
    from qbotd.telemetry.keys import RobotKeys

    for robot_id in BAD_ROBOT_IDS + GOOD_ROBOT_IDS:
        try:
            parse_config({"daemon": {"robot_id": robot_id}})
            by_config = True
        except ConfigError:
            by_config = False
        try:
            RobotKeys(robot_id)
            by_keys = True
        except TelemetryConfigError:
            by_keys = False
        assert by_config == by_keys == (robot_id in GOOD_ROBOT_IDS), robot_id


def test_plant_seed_must_be_non_negative() -> None:
    with pytest.raises(ConfigError, match=r"^plant\.seed: must be >= 0 \(a numpy seed\), got -1$"):
        parse_config({"plant": {"seed": -1}})
    for seed in (0, 7, 2**63 - 1):
        assert parse_config({"plant": {"seed": seed}}).plant.seed == seed


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("forward_speed_scale", 0.0, "must be in (0, 2]"),
        ("omega_scale", 2.5, "must be in (0, 2]"),
        ("actuation_latency_s", -0.1, "must be >= 0"),
        ("angle_noise_rad", -1e-3, "must be >= 0"),
        ("bump_period_s", -1.0, "must be >= 0"),
        ("drop_fraction", 1.0, "must be in [0, 1)"),
    ],
)
def test_plant_imperfections_are_checked_by_key(key: str, value: float, message: str) -> None:
    with pytest.raises(ConfigError, match=rf"^plant\.{key}: {re.escape(message)}"):
        parse_config({"plant": {key: value}})
