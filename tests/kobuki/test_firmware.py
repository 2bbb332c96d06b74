"""The simulated firmware, seen from the host side of its pty at the byte level."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import serial

from drivers.hal import Port
from drivers.kobuki.commands import (
    BaseControl,
    Command,
    GetControllerGain,
    GpOutput,
    RequestExtra,
    SetControllerGain,
    encode_packet,
)
from drivers.kobuki.feedback import FeedbackPacket, decode_feedback
from drivers.kobuki.firmware import KobukiFirmware
from drivers.kobuki.mock.control import ControlError, apply_line
from drivers.kobuki.parser import PacketParser
from drivers.kobuki.protocol import TICKS_PER_METRE, ExtraFlag
from drivers.plant import DiffDrivePlant, PlantParams
from drivers.serial_port import open_port
from tests.kobuki.conftest import wait_for

pytestmark = pytest.mark.system


class Host:
    """The raw host end: writes commands, collects decoded feedback packets."""

    def __init__(self, link: str) -> None:
        port = open_port(link)
        assert isinstance(port, serial.SerialBase)  # a pty, opened by pyserial
        port.reset_input_buffer()
        self.port: Port = port
        self.parser = PacketParser()
        self.payloads: list[bytes] = []

    def send(self, *cmds: Command) -> None:
        self.port.write(encode_packet(*cmds))

    def collect(self, seconds: float) -> list[FeedbackPacket]:
        end = time.monotonic() + seconds
        out: list[FeedbackPacket] = []
        while time.monotonic() < end:
            for payload in self.parser.feed(self.port.read(256)):
                self.payloads.append(payload)
                out.append(decode_feedback(payload))
        return out


@pytest.fixture
def host(link: str) -> Iterator[Host]:
    h = Host(link)
    yield h
    h.port.close()


@pytest.mark.timing
def test_stream_order_rate_and_counters(host: Host) -> None:
    packets = host.collect(1.2)
    assert 50 <= len(packets) <= 62
    ids = []
    payload, i = host.payloads[0], 0
    while i < len(payload):
        ids.append(payload[i])
        i += 2 + payload[i + 1]
    assert ids == [1, 3, 4, 5, 6, 13, 16]
    stamps = [p.basic.timestamp_ms for p in packets if p.basic]
    assert {(b - a) % 65536 for a, b in zip(stamps, stamps[1:], strict=False)} == {20}
    lengths = {len(p) for p in host.payloads}
    assert lengths <= {0x4D, 0x53} and 0x4D in lengths
    gyro = [p.gyro for p in packets if p.gyro]
    pairs = zip(gyro, gyro[1:], strict=False)
    assert all((b.frame_id - a.frame_id) % 256 == len(a.samples) for a, b in pairs)


@pytest.mark.timing
def test_base_control_semantics_and_encoders(host: Host, firmware: KobukiFirmware,
                                             plant: DiffDrivePlant) -> None:
    host.collect(0.1)
    host.send(BaseControl(257, 400))
    assert wait_for(lambda: plant.state().right_mps > 0.0, 1.0)
    state = plant.state()
    assert state.right_mps == pytest.approx(0.257)
    assert state.left_mps == pytest.approx(0.257 * (400 - 115) / (400 + 115))
    host.send(BaseControl(1000, 0))  # beyond the limit: the outer wheel is thresholded
    assert wait_for(lambda: plant.state().left_mps == pytest.approx(0.7), 1.0)
    host.send(BaseControl(115, 1))
    assert wait_for(lambda: plant.state().left_mps == pytest.approx(-0.115), 1.0)
    host.send(BaseControl(0, 0))
    before = host.collect(0.1)[-1].basic
    s0 = plant.state()
    host.send(BaseControl(300, 0))
    time.sleep(0.5)
    host.send(BaseControl(0, 0))
    time.sleep(0.1)
    after = host.collect(0.1)[-1].basic
    s1 = plant.state()
    assert before and after
    ticks = (after.left_encoder - before.left_encoder) % 65536
    assert ticks == pytest.approx((s1.left_m - s0.left_m) * TICKS_PER_METRE, abs=1.5)
    assert ticks == pytest.approx(0.15 * 11724.4, rel=0.1)


def test_several_sub_payloads_per_packet_and_replies(host: Host, firmware: KobukiFirmware) -> None:
    host.send(GpOutput(0x00F0), RequestExtra(ExtraFlag(0x0B)), GetControllerGain())
    packets = host.collect(0.2)
    reply = next(p for p in packets if p.udid is not None)
    assert str(reply.hardware_version) == "1.0.4" and str(reply.firmware_version) == "1.2.0"
    assert reply.controller_info is not None and reply.controller_info.kp == 100000
    assert sum(p.udid is not None for p in packets) == 1, "answered once, in the next packet"
    host.send(SetControllerGain(1, 50000, 10, 1000))
    info = next(p.controller_info for p in host.collect(0.2) if p.controller_info)
    assert (info.gain_type, info.kp, info.ki, info.kd) == (1, 50000, 10, 1000)


def test_garbage_from_the_host_is_dropped(host: Host, firmware: KobukiFirmware) -> None:
    host.port.write(b"\xaa\x55\xff" + bytes(range(256)) + b"\xaa\x55\x06\x01\x04")
    host.send(BaseControl(50, 0))
    assert wait_for(lambda: firmware.active_command() == BaseControl(50, 0), 1.0)
    assert firmware.parser_stats().garbage_bytes > 0


@pytest.mark.timing
def test_latency_watchdog_and_over_current(tmp_path: Path) -> None:
    plant = DiffDrivePlant(PlantParams())
    fw = KobukiFirmware(plant, link_path=tmp_path / "k", command_latency_s=0.2,
                        firmware_watchdog_s=0.5)
    with fw:
        host = Host(str(tmp_path / "k"))
        host.send(BaseControl(100, 0))
        sent = time.monotonic()
        assert wait_for(lambda: plant.state().left_mps > 0, 1.0)
        assert time.monotonic() - sent >= 0.18
        fw.set_sensors(over_current=0x03)
        assert wait_for(lambda: plant.state().left_mps == 0.0, 1.0)
        tripped = [p for p in host.collect(0.15) if p.basic][-1]
        assert tripped.basic and tripped.basic.over_current == 3
        assert tripped.current and tripped.current.left == 255
        fw.set_sensors(over_current=0)
        assert wait_for(lambda: plant.state().left_mps > 0, 1.0)
        assert wait_for(lambda: fw.active_command() == BaseControl(0, 0), 1.5), "watchdog"
        host.port.close()


def test_step_plant_false_only_commands_and_samples(tmp_path: Path) -> None:
    plant = DiffDrivePlant(PlantParams())
    with KobukiFirmware(plant, link_path=tmp_path / "k", step_plant=False) as fw:
        host = Host(str(tmp_path / "k"))
        host.send(BaseControl(200, 0))
        host.collect(0.3)
        assert plant.state().time_s == 0.0
        plant.step(1.0)
        assert plant.state().pose.x_m == pytest.approx(0.2)
        last = host.collect(0.1)[-1]
        assert last.basic is not None
        assert fw.active_command() == BaseControl(200, 0)
        host.port.close()


@pytest.mark.parametrize("line", ["garbage -1", "garbage", "silence abc", "unplug 1e9",
                                  "bumper sideways", "bumper press up", "charger 5",
                                  "battery 99", "cliff maybe", "teleport 1 2"])
def test_control_language_rejects_malformed_lines(line: str, firmware: KobukiFirmware) -> None:
    with pytest.raises(ControlError):
        apply_line(firmware, line)


def test_control_language_sets_sensors(firmware: KobukiFirmware) -> None:
    for line in ("bumper press", "bumper press left", "wheel_drop on right", "button press B1",
                 "charger 22", "battery 13.9", "  # a comment", ""):
        assert apply_line(firmware, line) is None
    s = firmware.sensors()
    assert (s.bumper, s.wheel_drop, s.buttons, s.charger, s.battery_v) == (6, 1, 2, 22, 13.9)
    apply_line(firmware, "bumper release all")
    assert firmware.sensors().bumper == 0
