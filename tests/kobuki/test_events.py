"""Edge events from consecutive basic-sensor readings."""

from __future__ import annotations

from drivers.kobuki.events import EventDetector, EventKind, KobukiEvent
from drivers.kobuki.feedback import BasicSensors


def reading(**kw: int) -> BasicSensors:
    base = {"timestamp_ms": 0, "bumper": 0, "wheel_drop": 0, "cliff": 0, "left_encoder": 0,
            "right_encoder": 0, "left_pwm": 0, "right_pwm": 0, "buttons": 0, "charger": 0,
            "battery_dv": 160, "over_current": 0}
    return BasicSensors(**{**base, **kw})


def kinds(events: list[KobukiEvent]) -> list[tuple[str, str]]:
    return [(e.kind, e.detail) for e in events]


def test_edges() -> None:
    det = EventDetector()
    assert det.update(reading(), 0.0) == []
    assert kinds(det.update(reading(bumper=2), 1.0)) == [("bumper_pressed", "centre")]
    assert det.update(reading(bumper=2), 1.1) == []
    assert kinds(det.update(reading(bumper=6, cliff=1), 1.2)) == [
        ("bumper_pressed", "left"), ("cliff", "right detected")]
    assert kinds(det.update(reading(bumper=0), 1.3)) == [
        ("bumper_released", "centre"), ("bumper_released", "left"), ("cliff", "right cleared")]
    assert kinds(det.update(reading(wheel_drop=2, buttons=1, over_current=3), 1.4)) == [
        ("wheel_drop", "left dropped"), ("button", "b0 pressed"),
        ("overcurrent", "left tripped"), ("overcurrent", "right tripped")]


def test_power_events() -> None:
    det = EventDetector()
    det.update(reading(), 0.0)
    assert kinds(det.update(reading(charger=22), 1.0)) == [("charger", "adapter charging")]
    assert kinds(det.update(reading(charger=22, battery_dv=139), 2.0)) == [
        (EventKind.BATTERY_LOW, "13.9 V")]
    assert kinds(det.update(reading(charger=22, battery_dv=131), 3.0)) == [
        (EventKind.BATTERY_CRITICAL, "13.1 V")]
    assert det.update(reading(charger=22, battery_dv=130), 3.0) == []


def test_pressed_at_start_up_is_reported() -> None:
    events = EventDetector().update(reading(bumper=1), 0.5)
    assert kinds(events) == [("bumper_pressed", "right")]
    assert events[0].stamp_s == 0.5
