"""The port has one owner: writes never meet a closed port, and a write that times out
(the other end not reading) is counted and logged, not a lost link."""

from __future__ import annotations

import logging
import time

import pytest

from drivers.hal import DriveCommand
from drivers.kobuki.commands import BaseControl
from drivers.kobuki.driver import KobukiBase
from drivers.kobuki.firmware import KobukiFirmware
from tests.kobuki.conftest import wait_for

pytestmark = pytest.mark.system


@pytest.mark.slow
@pytest.mark.timing
def test_a_deaf_base_times_writes_out_without_losing_the_link(
    firmware: KobukiFirmware, base: KobukiBase, caplog: pytest.LogCaptureFixture
) -> None:
    # A new speed every millisecond is a packet each: the pty's ~19 kB buffer fills in
    # about two seconds while the firmware does not read (as a starved simulator).
    firmware.deaf(4.0)
    end = time.monotonic() + 4.0
    i = 0
    with caplog.at_level(logging.WARNING, logger="drivers.kobuki"):
        while time.monotonic() < end and base.health().write_timeouts == 0:
            base.command(DriveCommand(0.001 * (i % 100), 0.0))
            i += 1
            time.sleep(0.001)
        assert wait_for(lambda: base.health().write_timeouts > 0, 2.0), base.health()
        health = base.health()
        assert health.reconnects == 0 and health.write_errors == 0, health
        assert health.connected and health.online, health
        # logged by the transmission thread just after it counted the timeout
        assert wait_for(lambda: any("timed out" in r.getMessage() for r in caplog.records), 1.0)
    # Once the firmware reads again, commands get through.
    base.stop()
    assert wait_for(lambda: firmware.active_command() == BaseControl(0, 0), 6.0)
    assert base.health().reconnects == 0


def test_unplugs_under_a_stream_of_commands_never_write_a_closed_port(
    firmware: KobukiFirmware, link: str, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.DEBUG, logger="drivers.kobuki"), \
            KobukiBase.from_url(link, reconnect_initial_s=0.01, reconnect_max_s=0.02) as base:
        assert base.wait_online(3.0)
        for cycle in range(8):
            firmware.unplug(0.05)
            end = time.monotonic() + 0.25
            i = 0
            while time.monotonic() < end:
                base.command(DriveCommand(0.001 * (i % 50 + cycle), 0.0))
                i += 1
                time.sleep(0.0005)
        assert wait_for(lambda: base.health().online, 3.0)
        base.stop()
    messages = [r.getMessage() for r in caplog.records]
    # A write may fail with EIO when the device vanishes under it (a real loss); it must
    # never be handed a port already closed ("'NoneType' object cannot be interpreted as
    # an integer", or a closed descriptor).
    closed = [m for m in messages if "NoneType" in m or "Bad file descriptor" in m]
    assert not closed, closed
