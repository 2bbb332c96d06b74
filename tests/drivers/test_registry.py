"""Drivers by URL: parsing, the registry's schemes and errors, the old config keys, and
what the registry opens (the in-process plant, a scheme registered by hand)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from drivers.driver_url import DriverUrl
from drivers.hal import BaseEventKind, DriveCommand, Pose2D
from drivers.natnet.options import NatNetOptions, options_for_url
from drivers.options import DriverOptionError
from drivers.plant_driver import PlantBase
from drivers.registry import DriverContext, DriverKind, DriverSpec, Registry, default_registry
from qbotd.config import ConfigError, SafetySection, parse_config
from qbotd.control.safety import base_event_reason
from tests.lazy_imports import modules_loaded_by


def test_urls_parse_into_their_parts() -> None:
    url = DriverUrl.parse("natnet://192.168.1.10:1600?body=3&multicast=239.255.42.99", "drivers.pose")
    assert (url.scheme, url.host, url.port, url.path) == ("natnet", "192.168.1.10", 1600, "")
    assert dict(url.query) == {"body": "3", "multicast": "239.255.42.99"}
    assert DriverUrl.parse("kobuki:///dev/kobuki").path == "/dev/kobuki"
    assert DriverUrl.parse("odometry:?start=1,2,3").query["start"] == "1,2,3"
    assert DriverUrl.parse("plant:").scheme == "plant"


@pytest.mark.parametrize(("text", "message"), [
    ("plant", "must be a driver URL"),
    ("1abc:", "has no valid scheme"),
    ("natnet://h?body=1&body=2", "gives 'body' twice"),
    ("natnet://h:99999", "drivers.pose"),
])  # fmt: skip
def test_bad_urls_name_the_key(text: str, message: str) -> None:
    with pytest.raises(DriverOptionError, match="drivers.pose") as info:
        DriverUrl.parse(text, "drivers.pose")
    assert message in str(info.value)


def test_the_natnet_url_wins_over_its_section() -> None:
    url = DriverUrl.parse("natnet://10.0.0.5:1600?body=4&multicast=239.255.42.99&data_port=1700&local=10.0.0.2", "drivers.pose")
    n = options_for_url(url, NatNetOptions(server="127.0.0.1", rigid_body_id=1), "natnet")
    assert (n.server, n.command_port, n.rigid_body_id) == ("10.0.0.5", 1600, 4)
    assert (n.multicast_group, n.data_port, n.local_interface) == ("239.255.42.99", 1700, "10.0.0.2")
    assert options_for_url(DriverUrl.parse("natnet:"), n, "natnet") == n
    with pytest.raises(DriverOptionError, match=r"unknown parameter 'rigid' \(known: body, multicast, data_port, local, rotation\)"):
        options_for_url(DriverUrl.parse("natnet://h?rigid=1"), n, "natnet")
    with pytest.raises(DriverOptionError, match=r"'natnet://h\?multicast=10\.0\.0\.1': multicast_group"):
        options_for_url(DriverUrl.parse("natnet://h?multicast=10.0.0.1"), n, "natnet")


def test_an_unknown_scheme_lists_the_known_ones() -> None:
    with pytest.raises(ConfigError) as info:
        parse_config({"drivers": {"base": "turtlebot:///dev/ttyACM0"}})
    assert "drivers.base: unknown driver scheme 'turtlebot' (known: kobuki, natnet, odometry, plant" in str(info.value)


@pytest.mark.parametrize(("drivers", "message"), [
    ({"base": "natnet:"}, "drivers.base: 'natnet:': natnet: is not a base driver (it provides pose)"),
    ({"pose": "kobuki:"}, "drivers.pose: 'kobuki:': kobuki: is not a pose driver"),
    ({"base": "kobuki:", "pose": "plant:"}, "plant: is base and pose source together"),
    ({"base": "plant:?noise=1", "pose": "plant:"}, "unknown parameter 'noise'"),
    ({"base": "kobuki:", "pose": "odometry:?start=1,2"}, "start must be x,y,theta"),
    ({"base": 3}, "drivers.base: must be a driver URL"),
    ({"bus": "x:"}, "drivers.bus: unknown key"),
])  # fmt: skip
def test_driver_choices_that_cannot_work_are_refused(drivers: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_config({"drivers": drivers})
    assert message in str(info.value)


def test_the_defaults_are_the_plant() -> None:
    config = parse_config({})
    assert (str(config.drivers.base), str(config.drivers.pose)) == ("plant:", "plant:")
    assert (config.drive_sink, config.pose_source) == ("plant", "plant")


def test_the_old_keys_map_to_urls() -> None:
    config = parse_config({"pose_source": "natnet", "drive_sink": "kobuki", "kobuki": {"port": "/dev/ttyUSB0"}})
    assert (str(config.drivers.base), str(config.drivers.pose)) == ("kobuki:", "natnet:")
    assert config.kobuki.port == "/dev/ttyUSB0"  # the driver's option, as before
    odo = parse_config({"pose_source": "odometry", "drive_sink": "kobuki",
                        "kobuki": {"odometry_start_pose": [1, 2, 0.5]}})  # fmt: skip
    assert str(odo.drivers.pose) == "odometry:?start=1.0,2.0,0.5"
    assert parse_config({}).replace(drive_sink="kobuki", pose_source="odometry").drive_sink == "kobuki"


@pytest.mark.parametrize(("data", "message"), [
    ({"drive_sink": "kobuki", "drivers": {"base": "kobuki:"}}, "drive_sink: give drivers.base only"),
    ({"pose_source": "gps"}, "pose_source: must be one of kobuki, natnet, odometry, plant, got 'gps' (an old key: drivers.pose takes any driver URL)"),
    ({"kobuki": {"odometry_start_pose": [0, 0, 0]}}, 'kobuki.odometry_start_pose: replaced by drivers.pose = "odometry:?start=X,Y,THETA"'),
    ({"pose_source": "odometry", "drive_sink": "kobuki", "kobuki": {"odometry_start_pose": [0, 0]}}, "kobuki.odometry_start_pose: must be 3 finite numbers"),
])  # fmt: skip
def test_old_keys_that_conflict_are_refused_naming_the_new(data: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_config(data)
    assert message in str(info.value)


def test_the_plant_opens_as_base_and_pose_and_advances_on_the_clock() -> None:
    now = [100.0]
    context = DriverContext(clock=lambda: now[0], wheel_base_m=0.235)
    options = {"start_pose": (1.0, 2.0, 0.0)}
    base = default_registry().open_base("plant:", options, context)
    pose = default_registry().open_pose_source("plant:", options, context, base=base)
    assert isinstance(base, PlantBase) and base.silence().last_feedback_age_s == 0.0 and base.stopped()
    base.odometry()
    base.command(DriveCommand(0.5, 0.0))
    now[0] += 1.0
    assert math.isclose(base.odometry().pose.x_m, 1.5, abs_tol=1e-6)
    sample = pose.latest()
    assert sample is not None and math.isclose(sample.pose_in_world.x_m, 1.5, abs_tol=1e-6)
    with pytest.raises(DriverOptionError, match=r"plant\.forward_speed_scale"):
        default_registry().open_base("plant:", {"forward_speed_scale": 5.0}, context)


def test_a_registered_scheme_is_opened_and_events_map_by_kind() -> None:
    opened: list[str] = []

    def factory(url: DriverUrl, options: object, context: DriverContext) -> PlantBase:
        from drivers.plant import DiffDrivePlant

        opened.append(url.text)
        return PlantBase(DiffDrivePlant(pose=Pose2D(0.0, 0.0, 0.0)))

    registry = Registry([DriverSpec("toy", open_base=factory)], entry_points=False)
    assert registry.spec("toy").kinds == {DriverKind.BASE}
    base = registry.open_base("toy://anything")
    assert opened == ["toy://anything"]
    assert isinstance(base, PlantBase)
    base.inject(BaseEventKind.CLIFF, "left detected")
    base.inject(BaseEventKind.BUTTON, "b0 pressed")
    reasons = [base_event_reason(e, SafetySection()) for e in base.events()]
    assert reasons == ["cliff (left detected)", None]
    with pytest.raises(DriverOptionError, match=r"unknown driver scheme 'kobuki' \(known: toy\)"):
        registry.open_base("kobuki:")


def test_stop_base_of_an_in_process_plant_has_nothing_to_stop(tmp_path: Path) -> None:
    from qbotd.cli.stop_base import EXIT_STOPPED, stop_base

    assert stop_base(parse_config({})) == EXIT_STOPPED


def test_listing_the_builtin_schemes_imports_no_driver() -> None:
    # qbotctl and the config check list the schemes; the plant (and numpy) load on open.
    heavy = ("drivers.plant", "drivers.plant_driver", "drivers.kobuki.driver",
             "drivers.natnet.client", "serial")  # fmt: skip
    assert modules_loaded_by("import drivers.builtin", heavy) == []
