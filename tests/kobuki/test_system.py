"""The driver against the simulated firmware over a real pseudo-terminal."""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path

import pytest

from drivers.hal import BaseEventKind, DriveCommand, DriveSink, Port
from drivers.kobuki.commands import BaseControl, GetControllerGain, RequestExtra
from drivers.kobuki.driver import KobukiBase
from drivers.kobuki.events import KobukiEvent
from drivers.kobuki.firmware import KobukiFirmware
from drivers.kobuki.state import KobukiFeedback
from drivers.plant import DiffDrivePlant, PlantParams
from tests.kobuki.conftest import wait_for

pytestmark = pytest.mark.system


def hold(base: KobukiBase, cmd: DriveCommand, seconds: float) -> None:
    """Command ``cmd`` for ``seconds`` (refreshed at 20 Hz, like a control loop), then stop."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        base.command(cmd)
        time.sleep(min(0.05, max(0.0, end - time.monotonic())))
    base.stop()


def seen_kind(base: KobukiBase, log: list[KobukiEvent], kind: str) -> bool:
    log.extend(base.events())
    return any(e.kind == kind for e in log)


def settled(base: KobukiBase, firmware: KobukiFirmware) -> bool:
    """Stopped, and the odometry has seen the stop."""
    return wait_for(lambda: firmware.active_command() == BaseControl(0, 0), 1.0) and wait_for(
        lambda: abs(base.odometry().v_mps) < 1e-6 and abs(base.odometry().omega_radps) < 1e-3, 1.0
    )


def test_it_is_a_drive_sink(firmware: KobukiFirmware, base: KobukiBase) -> None:
    # Driven only through the DriveSink interface, as the daemon drives it.
    sink: DriveSink = base
    sink.command(DriveCommand(0.1, 0.0))
    assert wait_for(lambda: firmware.active_command() == BaseControl(100, 0), 1.0)
    sink.stop()
    assert wait_for(lambda: firmware.active_command() == BaseControl(0, 0), 1.0)
    sink.close()
    assert not base.health().connected
    time.sleep(0.1)  # the firmware reads every 20 ms: let it take the closing stop
    n_after_close = len(firmware.received())
    base.command(DriveCommand(0.2, 0.0))  # after close: ignored, nothing more is sent
    time.sleep(0.1)
    assert firmware.active_command() == BaseControl(0, 0)
    assert len(firmware.received()) == n_after_close


def test_drive_straight_0_2_for_2_s(base: KobukiBase, firmware: KobukiFirmware,
                                    plant: DiffDrivePlant) -> None:
    start, truth0 = base.odometry(), plant.state()
    hold(base, DriveCommand(0.2, 0.0), 2.0)
    assert settled(base, firmware)
    end, truth = base.odometry(), plant.state()
    travelled = math.hypot(end.pose.x_m - start.pose.x_m, end.pose.y_m - start.pose.y_m)
    assert travelled == pytest.approx(0.40, abs=0.02)
    true_travel = math.hypot(truth.pose.x_m - truth0.pose.x_m, truth.pose.y_m - truth0.pose.y_m)
    assert travelled == pytest.approx(true_travel, abs=2e-3)  # encoder quantisation only
    assert abs(end.pose.theta_rad - start.pose.theta_rad) < 0.01


@pytest.mark.parametrize("wheel_base_m", [0.230, 0.235])
def test_turn_1_radps_for_2_s(wheel_base_m: float, tmp_path: Path) -> None:
    plant = DiffDrivePlant(PlantParams(wheel_base_m=wheel_base_m))
    with KobukiFirmware(plant, link_path=tmp_path / "kobuki") as firmware, \
            KobukiBase.from_url(str(tmp_path / "kobuki")) as base:
        assert base.wait_online(3.0)
        start, theta0 = base.odometry(), plant.state().pose.theta_rad
        hold(base, DriveCommand(0.0, 1.0), 2.0)
        assert settled(base, firmware)
        turned = base.odometry().pose.theta_rad - start.pose.theta_rad
        true_turn = plant.state().pose.theta_rad - theta0
        # The firmware turns the wheels for b = 0.230; a wider base turns proportionally less.
        assert turned == pytest.approx(2.0 * 0.230 / wheel_base_m, abs=0.06)
        assert turned == pytest.approx(true_turn, abs=0.01)  # gyro heading is the truth
        assert math.hypot(base.odometry().pose.x_m, base.odometry().pose.y_m) < 0.01


@pytest.mark.timing
def test_bumper_event_within_two_feedback_periods(tmp_path: Path, firmware: KobukiFirmware,
                                                  link: str) -> None:
    seen: list[KobukiFeedback] = []
    lock = threading.Lock()

    def on_feedback(fb: KobukiFeedback) -> None:
        with lock:
            seen.append(fb)

    with KobukiBase.from_url(link, on_feedback=on_feedback) as base:
        assert base.wait_online(3.0)
        base.events()
        injected_at_ms = firmware.timestamp_ms
        firmware.set_sensors(bumper=0x02)
        log: list[KobukiEvent] = []
        assert wait_for(lambda: seen_kind(base, log, "bumper_pressed"), 1.0)
        event = next(e for e in log if e.kind == "bumper_pressed")
        with lock:
            first = next(fb for fb in seen if fb.basic.bumper)
        assert event.detail == "centre"
        assert event.stamp_s == first.received_s
        assert (first.basic.timestamp_ms - injected_at_ms) % 65536 <= 40
        firmware.set_sensors(bumper=0)
        assert wait_for(lambda: seen_kind(base, log, "bumper_released"), 1.0)


@pytest.mark.timing
def test_unplug_and_replug_reconnects_within_2_s(firmware: KobukiFirmware, link: str,
                                                 plant: DiffDrivePlant) -> None:
    with KobukiBase.from_url(link) as base:
        assert base.wait_online(3.0)
        firmware.unplug(0.5)
        assert wait_for(lambda: not base.health().online, 2.0)
        assert wait_for(lambda: firmware.device_path is not None, 3.0)
        replugged = time.monotonic()
        assert wait_for(lambda: base.health().online, 2.0), base.health()
        assert time.monotonic() - replugged < 2.0
        kinds = [e.kind for e in base.events()]
        offline, online = BaseEventKind.OFFLINE, BaseEventKind.ONLINE
        assert offline in kinds and kinds.index(online, kinds.index(offline)) > 0
        assert base.health().reconnects >= 1
        x0 = plant.state().pose.x_m
        hold(base, DriveCommand(0.2, 0.0), 0.5)
        assert wait_for(lambda: plant.state().pose.x_m - x0 > 0.05, 1.0), "resumes driving"


def test_close_sends_an_explicit_stop(firmware: KobukiFirmware, link: str) -> None:
    base = KobukiBase.from_url(link)
    assert base.wait_online(3.0)
    base.command(DriveCommand(0.2, 0.0))
    assert wait_for(lambda: firmware.active_command() == BaseControl(200, 0), 1.0)
    n_before = len(firmware.received())
    base.close()
    assert wait_for(lambda: firmware.active_command() == BaseControl(0, 0), 1.0)
    assert firmware.received()[n_before:][-1].command == BaseControl(0, 0)
    base.close()  # idempotent


@pytest.mark.timing
def test_host_watchdog_stops_a_stale_command(firmware: KobukiFirmware, base: KobukiBase) -> None:
    base.command(DriveCommand(0.1, 0.0))
    assert wait_for(lambda: firmware.active_command() == BaseControl(100, 0), 1.0)
    sent = time.monotonic()
    assert wait_for(lambda: firmware.active_command() == BaseControl(0, 0), 1.5)
    assert 0.4 < time.monotonic() - sent < 1.2


@pytest.mark.timing
def test_versions_udid_and_gain_are_requested_until_answered(firmware: KobukiFirmware,
                                                             base: KobukiBase) -> None:
    assert wait_for(lambda: base.health().udid is not None and
                    base.health().controller_gain is not None, 3.0)
    health = base.health()
    assert (health.hardware_version, health.firmware_version) == ("1.0.4", "1.2.0")
    assert health.udid == "97713968-842422349-1361404194"
    assert health.controller_gain is not None and health.controller_gain.kp == 100000
    time.sleep(0.6)
    requests = [r for r in firmware.received()
                if isinstance(r.command, (RequestExtra, GetControllerGain))]
    assert 1 <= len(requests) <= 4, "requests stop once answered"


@pytest.mark.timing
def test_faults_do_not_lose_packets_or_crash(firmware: KobukiFirmware, base: KobukiBase) -> None:
    ok0 = base.health().packets_ok
    ts0 = firmware.timestamp_ms
    for inject in (firmware.inject_garbage, firmware.inject_false_headers,
                   firmware.inject_inner_headers, firmware.split_writes):
        inject(30 if inject == firmware.inject_garbage else 5)
        time.sleep(0.15)
    firmware.corrupt_checksums(3)
    time.sleep(0.3)
    sent = ((firmware.timestamp_ms - ts0) % 65536) // 20
    got = base.health().packets_ok - ok0
    assert got >= sent - 3 - 2, (sent, got, base.health())  # only the 3 corrupted are lost
    assert base.health().packets_dropped >= 3
    assert base.health().online


def test_silence_goes_offline_and_comes_back(firmware: KobukiFirmware, base: KobukiBase) -> None:
    base.events()
    firmware.silence(0.6)
    assert wait_for(lambda: not base.health().online, 1.0)
    assert wait_for(lambda: base.health().online, 3.0)
    assert [e.kind for e in base.events()][:2] == ["offline", "online"]


@pytest.mark.timing
def test_opener_failures_back_off_without_crashing(tmp_path: Path) -> None:
    from drivers.serial_port import open_port

    attempts: list[float] = []

    def opener() -> Port:
        attempts.append(time.monotonic())
        return open_port(str(tmp_path / "absent"))

    with KobukiBase(opener, reconnect_initial_s=0.02, reconnect_max_s=0.16) as base:
        assert wait_for(lambda: len(attempts) >= 7, 2.0), attempts
        health = base.health()
        assert not health.online and not health.connected
        assert health.last_error is not None and "open failed" in health.last_error
        base.command(DriveCommand(0.3, 0.0))  # accepted, goes nowhere, never raises
    gaps = [b - a for a, b in zip(attempts, attempts[1:], strict=False)][:6]
    # Doubling from 20 ms, capped at 160 ms: 20, 40, 80, 160, 160, 160 ms. Measured at
    # load 5 (2 cores, 5 runs): each gap 0.3 to 3.4 ms above its nominal value; load only
    # lengthens a gap.
    for gap, nominal in zip(gaps, [0.02, 0.04, 0.08, 0.16, 0.16, 0.16], strict=True):
        assert nominal - 0.002 <= gap <= nominal + 0.1, gaps


def test_random_feedback_garbage_never_moves_the_robot(firmware: KobukiFirmware,
                                                       base: KobukiBase) -> None:
    # The robot is commanded to move while garbage, false headers and bad checksums
    # arrive: it executes exactly the command, never anything garbage made up, and
    # reception keeps going.
    commanded = BaseControl(100, 0)
    ok0 = base.health().packets_ok
    for _ in range(10):
        base.command(DriveCommand(0.1, 0.0))
        firmware.inject_garbage(400)
        firmware.inject_false_headers(2)
        firmware.corrupt_checksums(1)
        time.sleep(0.05)
    base.stop()
    assert wait_for(lambda: firmware.active_command() == BaseControl(0, 0), 1.0)
    sent = [r.command for r in firmware.received() if isinstance(r.command, BaseControl)]
    assert commanded in sent, "the robot was commanded to move"
    assert set(sent) <= {commanded, BaseControl(0, 0)}
    health = base.health()
    assert health.online and health.garbage_bytes > 1000
    assert health.packets_ok - ok0 >= 10, "reception went on through the garbage"
    assert not [e for e in base.events() if e.kind != "online"], "no made-up sensor events"
