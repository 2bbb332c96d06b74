"""The command schedule: watchdog, re-sends, requests until answered (pure, simulated time)."""

from __future__ import annotations

from drivers.kobuki.commands import BaseControl, GetControllerGain, RequestExtra
from drivers.kobuki.scheduler import STOP, CommandScheduler


def schedule() -> CommandScheduler:
    return CommandScheduler(watchdog_s=0.5, resend_period_s=0.1, request_period_s=0.5)


def test_changes_go_out_at_once_and_repeats_are_paced() -> None:
    s = schedule()
    s.need_versions = s.need_gain = False
    s.set_command(BaseControl(100, 0), 0.0)
    assert s.due(0.0, online=True) == [BaseControl(100, 0)]
    assert s.due(0.05, online=True) == []
    assert s.due(0.10, online=True) == [BaseControl(100, 0)]
    s.set_command(BaseControl(120, 0), 0.11)
    assert s.due(0.11, online=True) == [BaseControl(120, 0)]


def test_watchdog_replaces_a_stale_command_by_a_stop() -> None:
    s = schedule()
    s.need_versions = s.need_gain = False
    s.set_command(BaseControl(100, 0), 0.0)
    s.due(0.0, online=True)
    assert s.due(0.49, online=True) == [BaseControl(100, 0)]
    assert s.due(0.51, online=True) == [STOP]
    assert s.wanted(10.0) == STOP


def test_only_stops_before_the_base_is_online() -> None:
    s = schedule()
    s.set_command(BaseControl(100, 0), 0.0)
    assert s.due(0.0, online=False) == []
    s.set_command(STOP, 0.1)
    assert s.due(0.1, online=False) == [STOP]


def test_requests_repeat_until_answered_and_again_after_reconnect() -> None:
    s = schedule()
    first = s.due(0.0, online=True)
    assert any(isinstance(c, RequestExtra) and int(c.flags) == 0x0B for c in first)
    assert GetControllerGain() in first
    assert not any(isinstance(c, RequestExtra) for c in s.due(0.2, online=True))
    assert any(isinstance(c, RequestExtra) for c in s.due(0.5, online=True))
    s.need_versions = s.need_gain = False
    assert s.due(1.5, online=True) in ([], [STOP])
    s.on_connect()
    assert GetControllerGain() in s.due(1.6, online=True)
