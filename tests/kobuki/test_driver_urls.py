"""The driver over pyserial URLs: loop:// (its own bytes come back) and spy:// (a logged pty)."""

from __future__ import annotations

from pathlib import Path

import pytest
import serial

from drivers.errors import NotConnectedError
from drivers.hal import DriveCommand, Port
from drivers.kobuki.commands import BaseControl
from drivers.kobuki.driver import KobukiBase
from drivers.kobuki.firmware import KobukiFirmware
from drivers.serial_port import open_port
from tests.kobuki.conftest import wait_for


def latest_stamp_ms(base: KobukiBase) -> int | None:
    """The firmware timestamp of the driver's newest feedback, None before any."""
    fb = base.latest()
    return None if fb is None else fb.basic.timestamp_ms


def test_loop_url_decodes_what_is_written_and_survives_its_own_echo(vectors_dir: Path) -> None:
    port = open_port("loop://")
    opened: list[Port] = []

    def opener() -> Port:
        opened.append(port)
        return port

    with KobukiBase(opener) as base:
        assert wait_for(lambda: bool(opened), 1.0)
        port.write((vectors_dir / "tortuga_stream.bin").read_bytes())
        assert wait_for(lambda: latest_stamp_ms(base) == 61880, 1.0)
        fb = base.latest()
        assert fb is not None and fb.battery_v == 15.9 and fb.basic.charger == 18
        assert base.health().online
        base.command(DriveCommand(0.1, 0.0))  # echoed back: id 1 with length 4, skipped
        assert wait_for(lambda: base.health().undecodable_subpayloads > 0, 1.0)
        assert base.latest() is fb
    assert isinstance(port, serial.SerialBase)  # loop:// is pyserial's own port
    assert not port.is_open


def test_from_url_loop() -> None:
    with KobukiBase.from_url("loop://") as base:
        assert wait_for(lambda: base.health().connected, 1.0)
        base.stop()
        assert base.latest() is None


def test_spy_url_against_the_firmware(firmware: KobukiFirmware, link: str, tmp_path: Path) -> None:
    log = tmp_path / "spy.txt"
    with KobukiBase.from_url(f"spy://{link}?file={log}") as base:
        assert base.wait_online(3.0)
        base.command(DriveCommand(0.1, 0.0))
        assert wait_for(lambda: firmware.active_command() == BaseControl(100, 0), 1.0)
    text = log.read_text()
    assert "TX   0000  AA 55 06 01 04 64 00 00  00 67" in text, "base control (100, 0) logged"
    assert "RX" in text


def test_open_port_reports_a_missing_device_as_not_connected(tmp_path: Path) -> None:
    missing = tmp_path / "nothing"
    with pytest.raises(NotConnectedError, match=f"cannot open {missing}"):
        open_port(str(missing))
    # and the driver, which keeps trying, reports it as not connected, naming the device
    with KobukiBase.from_url(str(missing)) as base:
        assert wait_for(lambda: base.health().last_error is not None, 1.0)
        health = base.health()
        assert not health.connected and not health.online
        assert health.last_error is not None and str(missing) in health.last_error


def test_a_failing_feedback_callback_does_not_stop_reception(vectors_dir: Path) -> None:
    port = open_port("loop://")
    calls: list[int] = []

    def broken(fb: object) -> None:
        calls.append(1)
        raise RuntimeError("callback bug")

    with KobukiBase(lambda: port, on_feedback=broken) as base:
        assert wait_for(lambda: base.health().connected, 1.0)
        port.write((vectors_dir / "tortuga_stream.bin").read_bytes())
        assert wait_for(lambda: len(calls) == 3, 1.0)
        assert latest_stamp_ms(base) == 61880
