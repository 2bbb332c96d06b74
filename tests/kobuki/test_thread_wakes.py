"""What the driver's threads cost: the transmitter wakes for a changed command or a due
send only (not for every command() call), the reader once per packet."""

from __future__ import annotations

import time

import pytest

from drivers.hal import DriveCommand
from drivers.kobuki.commands import BaseControl, Command
from drivers.kobuki.driver import KobukiBase
from drivers.kobuki.firmware import KobukiFirmware
from drivers.kobuki.scheduler import STOP, CommandScheduler
from tests.kobuki.conftest import wait_for

TICK_S = 0.01  # the control loop's period


class TransmitModel:
    """The transmission thread's decisions in simulated time: it wakes when set_command
    says the command must go out, or at the deadline next_due_s gave at its last wake
    (as drivers.kobuki.transmit does), and sends what due() returns."""

    def __init__(self, schedule: CommandScheduler) -> None:
        self.schedule = schedule
        self.wakes = 0
        self.sent: list[tuple[float, Command]] = []
        self._deadline_s = schedule.next_due_s(0.0, online=True)

    def _wake(self, now: float) -> None:
        self.wakes += 1
        self.sent += [(now, c) for c in self.schedule.due(now, online=True)]
        self._deadline_s = self.schedule.next_due_s(now, online=True)

    def advance(self, until_s: float) -> None:
        while self._deadline_s <= until_s:
            self._wake(max(self._deadline_s, 0.0))

    def command(self, cmd: BaseControl, now: float) -> None:
        self.advance(now)
        if self.schedule.set_command(cmd, now):
            self._wake(now)


def model() -> TransmitModel:
    s = CommandScheduler(watchdog_s=0.5, resend_period_s=0.1, request_period_s=0.5)
    s.need_versions = s.need_gain = False
    return TransmitModel(s)


def test_a_steady_command_wakes_the_transmitter_once_a_resend_period() -> None:
    tx = model()
    n_ticks = 200  # 2 s of the 100 Hz loop, the same command each tick
    for k in range(n_ticks):
        tx.command(BaseControl(150, 0), k * TICK_S)
    tx.advance(n_ticks * TICK_S - 1e-9)
    # The stop of a new link, one send for the command, then one re-send every 0.1 s: 21,
    # not 200 command() wakes plus the 100 of a 20 ms poll (the transmitter before).
    assert tx.wakes == len(tx.sent) == 21
    assert tx.sent[0] == (0.0, STOP)
    commanded = tx.sent[1:]
    assert all(c == BaseControl(150, 0) for _, c in commanded)
    gaps = [b - a for (a, _), (b, _) in zip(commanded, commanded[1:], strict=False)]
    assert all(g == pytest.approx(0.1, abs=TICK_S) for g in gaps), gaps


def test_every_changed_command_goes_out_at_once() -> None:
    tx = model()
    for k in range(100):
        tx.command(BaseControl(100 + k % 3, 0), k * TICK_S)
        assert tx.sent[-1] == (k * TICK_S, BaseControl(100 + k % 3, 0))
    assert tx.wakes == 101  # with the stop of a new link


def test_the_watchdog_stop_goes_out_when_it_is_due() -> None:
    tx = model()
    for k in range(50):
        tx.command(BaseControl(200, 0), k * TICK_S)
    last_s = 49 * TICK_S
    tx.advance(last_s + 1.0)
    stops = [t for t, c in tx.sent[1:] if c == STOP]
    # at the watchdog's expiry, not at the next re-send after it; then re-sent as usual
    assert stops[0] == pytest.approx(last_s + 0.5, abs=1e-3), stops
    assert [round(b - a, 6) for a, b in zip(stops, stops[1:], strict=False)] == [0.1] * 4


@pytest.mark.timing
def test_the_threads_wake_per_packet_and_per_resend(
    firmware: KobukiFirmware, base: KobukiBase
) -> None:
    base.command(DriveCommand(0.1, 0.0))
    assert wait_for(lambda: firmware.active_command() != STOP, 2.0)
    time.sleep(0.1)
    before = base.health()
    start = time.monotonic()
    k = 0
    while time.monotonic() - start < 1.0 and k < 200:  # a steady command at 100 Hz
        base.command(DriveCommand(0.1, 0.0))
        k += 1
        time.sleep(TICK_S)
    after = base.health()
    # ~10 re-sends a second; the bound leaves room for a loaded machine (measured 10 to
    # 12 wakes on 2 busy cores).
    assert after.transmit_wakes - before.transmit_wakes <= 20, (before, after)
    assert after.port_writes - before.port_writes <= 20
    packets = after.packets_ok - before.packets_ok
    assert packets >= 25
    # one read per packet while the base streams (four selects and two reads before);
    # starved reads may split a packet now and then (measured 1.00 to 1.05).
    assert after.port_reads - before.port_reads <= 1.5 * packets + 2, (before, after)
