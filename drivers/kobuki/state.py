"""What the Kobuki driver reports: decoded sensors in SI units, and the link's health."""

from __future__ import annotations

import math
from dataclasses import dataclass

from drivers.hal import BaseHealth
from drivers.kobuki.feedback import BasicSensors, ControllerInfo, FeedbackPacket, RawGyro
from drivers.kobuki.protocol import (
    BATTERY_DV_PER_V,
    CDEG_TO_RAD,
    CURRENT_A_PER_UNIT,
    GYRO_DPS_PER_DIGIT,
)

__all__ = ["KobukiFeedback", "KobukiHealth", "feedback_from_packet", "gyro_in_robot_radps"]


@dataclass(frozen=True, slots=True)
class KobukiFeedback:
    """One feedback packet, decoded.

    received_s: host monotonic time of receipt. basic: the basic sensors block as on the
    wire (drivers.kobuki.feedback.BasicSensors: the firmware's 16-bit clock, encoders in
    ticks (wrapping), PWM as sent (signed), bit fields as on the wire, see
    drivers.kobuki.protocol Bumper, Cliff, ...); battery_v: its battery in volts.
    heading_rad: the firmware's gyro heading wrapped to (-pi, pi], None if the packet had no
    inertial block. gyro_radps: the raw gyro samples rotated into the robot frame (x, y, z).
    The full decode is in ``packet``.
    """

    received_s: float
    basic: BasicSensors
    battery_v: float
    heading_rad: float | None
    angle_rate_radps: float | None
    cliff_adc: tuple[int, int, int] | None
    current_a: tuple[float, float] | None
    digital_in: int | None
    analog_in: tuple[int, int, int, int] | None
    gyro_radps: tuple[tuple[float, float, float], ...]
    packet: FeedbackPacket


@dataclass(frozen=True, slots=True)
class KobukiHealth(BaseHealth):
    """The link as the driver sees it (drivers.hal.BaseHealth and the Kobuki's counters).

    online: valid feedback arrived within the stream timeout; connected: a port is open;
    reason: why it is not online ("" when it is).
    last_feedback_age_s: the base's silence, None before the first packet: time since the
    newest valid packet, counted only while the reception thread was listening (see
    drivers.kobuki.silence), so a starved reader is not a silent base. packets_ok /
    packets_dropped: parser counts; garbage_bytes: bytes skipped between packets;
    reconnects: successful re-opens after a loss; write_errors: failed writes (the port is
    reopened); write_timeouts: writes the other end did not take in time (counted, not
    fatal); stopped: feedback read after the last stop shows both wheels at rest.
    port_reads / port_writes: reads and writes that reached a port; transmit_wakes: passes
    of the transmission thread (what the threads cost, see deploy/KOBUKI.md).
    unheard_s: wall time, while a port was open, that the reception thread was not
    provably listening (it was paused, by load or the GIL, so the time did not count as
    the base's silence); a base that goes quiet goes offline later by what this grows.
    """

    packets_ok: int
    packets_dropped: int
    garbage_bytes: int
    undecodable_subpayloads: int
    reconnects: int
    write_errors: int
    write_timeouts: int
    stopped: bool
    hardware_version: str | None
    firmware_version: str | None
    udid: str | None
    controller_gain: ControllerInfo | None
    last_error: str | None
    port_reads: int = 0
    port_writes: int = 0
    transmit_wakes: int = 0
    unheard_s: float = 0.0


def gyro_in_robot_radps(gyro: RawGyro) -> tuple[tuple[float, float, float], ...]:
    """The sensor is mounted rotated +90 deg about z: robot x = -raw y, y = +raw x."""
    scale = GYRO_DPS_PER_DIGIT * math.pi / 180.0
    return tuple((-y * scale, x * scale, z * scale) for x, y, z in gyro.samples)


def feedback_from_packet(
    basic: BasicSensors, packet: FeedbackPacket, received_s: float
) -> KobukiFeedback:
    inertial, cliff, current = packet.inertial, packet.cliff_adc, packet.current
    gpi = packet.gp_input
    return KobukiFeedback(
        received_s=received_s,
        basic=basic,
        battery_v=basic.battery_dv / BATTERY_DV_PER_V,
        heading_rad=None if inertial is None else inertial.angle_cdeg * CDEG_TO_RAD,
        angle_rate_radps=None if inertial is None else inertial.angle_rate_cdeg_s * CDEG_TO_RAD,
        cliff_adc=None if cliff is None else (cliff.right, cliff.centre, cliff.left),
        current_a=None
        if current is None
        else (current.left * CURRENT_A_PER_UNIT, current.right * CURRENT_A_PER_UNIT),
        digital_in=None if gpi is None else gpi.digital_in,
        analog_in=None if gpi is None else gpi.analog_in,
        gyro_radps=() if packet.gyro is None else gyro_in_robot_radps(packet.gyro),
        packet=packet,
    )
