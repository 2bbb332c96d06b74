"""The world simulator names its drivers by URL; ``qbotd sim`` passes them on unread."""

from __future__ import annotations

from pathlib import Path

import pytest

from drivers.driver_url import DriverUrl
from drivers.kobuki.options import KobukiOptions, options_for_url
from drivers.options import DriverOptionError
from drivers.sim.world import WorldParams, WorldSim
from qbotd.config import Config
from qbotd.runtime.driver_factory import StartupError
from qbotd.sim.world_job import WorldProcess, _Ready, sim_config


def test_the_world_announces_urls_its_drivers_open(tmp_path: Path) -> None:
    link = tmp_path / "base.pty"
    with WorldSim(WorldParams(link_path=str(link), rigid_body_id=3)) as world:
        base, pose = DriverUrl.parse(world.base_url()), DriverUrl.parse(world.pose_url())
        assert (base.scheme, base.path) == ("kobuki", str(link.absolute()))
        assert options_for_url(base, KobukiOptions()).connect_timeout_s == 5.0
        assert (pose.scheme, pose.host, pose.port) == ("natnet", "127.0.0.1", world.command_port)
        assert dict(pose.query) == {"body": "3", "data_port": "0"}


def test_the_ready_line_gives_the_urls_and_a_bad_one_is_a_clear_error() -> None:
    ready = _Ready.parse("READY /dev/pts/7 40123 base=kobuki:///tmp/x?connect_timeout_s=5 "
                         "pose=natnet://127.0.0.1:40123?body=1&data_port=0\n")  # fmt: skip
    assert (ready.device, ready.command_port) == ("/dev/pts/7", 40123)
    assert ready.base_url == "kobuki:///tmp/x?connect_timeout_s=5"
    assert ready.pose_url == "natnet://127.0.0.1:40123?body=1&data_port=0"
    with pytest.raises(StartupError, match="READY line"):
        _Ready.parse("READY /dev/pts/7 40123\n")


def test_the_daemons_config_is_the_worlds_urls() -> None:
    world = WorldProcess(proc=None, link=Path("l"), device="/dev/pts/7",  # type: ignore[arg-type]
                         command_port=4, base_url="kobuki:///tmp/l", pose_url="natnet://127.0.0.1:4")  # fmt: skip
    config = sim_config(world, base=Config())
    assert (str(config.drivers.base), str(config.drivers.pose)) == (world.base_url, world.pose_url)


@pytest.mark.parametrize("value", ["soon", "0", "-1"])
def test_a_bad_connect_timeout_in_the_url_names_it(value: str) -> None:
    url = DriverUrl.parse(f"kobuki:///dev/kobuki?connect_timeout_s={value}", "drivers.base")
    with pytest.raises(DriverOptionError, match="drivers.base.*connect_timeout_s"):
        options_for_url(url, KobukiOptions())
