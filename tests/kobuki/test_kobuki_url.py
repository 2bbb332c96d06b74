"""The Kobuki through the registry: ``kobuki:///path`` opens the driver on that device (the
URL's path wins over ``[kobuki] port``), a base that does not answer is a clear error."""

from __future__ import annotations

from pathlib import Path

import pytest

from drivers.errors import NotConnectedError
from drivers.hal import BaseHealth, DriveCommand
from drivers.kobuki.firmware import KobukiFirmware
from drivers.registry import DriverContext, open_base
from tests.kobuki.conftest import wait_for


def test_the_url_names_the_device(firmware: KobukiFirmware, link: str, tmp_path: Path) -> None:
    options = {"port": str(tmp_path / "not-this-one"), "connect_timeout_s": 3.0}
    base = open_base(f"kobuki://{link}", options, DriverContext(silence_limit_s=0.3))
    try:
        health = base.silence()
        assert isinstance(health, BaseHealth) and health.online and health.connected
        base.command(DriveCommand(0.2, 0.0))
        assert wait_for(lambda: firmware.active_command().speed_mmps == 200, 2.0)
        base.stop()
        assert wait_for(lambda: firmware.active_command().speed_mmps == 0, 2.0)
    finally:
        base.close()


def test_a_silent_device_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(NotConnectedError, match="no Kobuki feedback on .*absent within 0.2 s"):
        open_base(f"kobuki://{tmp_path / 'absent'}", {"connect_timeout_s": 0.2})
