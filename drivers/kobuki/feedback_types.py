"""The values a Kobuki feedback packet carries, one frozen dataclass per sub-payload.

Fields stay in device units here (ticks, 0.01 deg, 0.1 V, 10 mA); the driver converts.
Decoding and encoding are in ``drivers.kobuki.feedback``, which also exports these.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = [
    "BasicSensors",
    "CliffAdc",
    "ControllerInfo",
    "DockingIr",
    "FeedbackPacket",
    "GpInput",
    "Inertial",
    "MotorCurrent",
    "RawGyro",
    "Udid",
    "Version",
]


@dataclass(frozen=True, slots=True)
class BasicSensors:
    """Id 1. Encoders in ticks (wrap at 65536), PWM signed, battery in 0.1 V."""

    timestamp_ms: int
    bumper: int
    wheel_drop: int
    cliff: int
    left_encoder: int
    right_encoder: int
    left_pwm: int
    right_pwm: int
    buttons: int
    charger: int
    battery_dv: int
    over_current: int


@dataclass(frozen=True, slots=True)
class DockingIr:
    right: int
    centre: int
    left: int


@dataclass(frozen=True, slots=True)
class Inertial:
    """Id 4. Factory-calibrated z heading in 0.01 deg and its rate in 0.01 deg/s."""

    angle_cdeg: int
    angle_rate_cdeg_s: int


@dataclass(frozen=True, slots=True)
class CliffAdc:
    """Id 5. 12-bit PSD readings, in wire order right, centre, left."""

    right: int
    centre: int
    left: int


@dataclass(frozen=True, slots=True)
class MotorCurrent:
    """Id 6. One byte per motor, in 10 mA."""

    left: int
    right: int


@dataclass(frozen=True, slots=True)
class Version:
    """Ids 10 and 11. ``legacy_raw`` holds the old 2-byte value when that form was sent."""

    major: int
    minor: int
    patch: int
    legacy_raw: int | None = None

    def __str__(self) -> str:
        return f"{self.major}.{self.minor}.{self.patch}"


@dataclass(frozen=True, slots=True)
class RawGyro:
    """Id 13. ``frame_id`` of the first sample; samples are raw (x, y, z) in sensor axes."""

    frame_id: int
    samples: tuple[tuple[int, int, int], ...]


@dataclass(frozen=True, slots=True)
class GpInput:
    """Id 16. Digital inputs bitfield and four 12-bit analog inputs."""

    digital_in: int
    analog_in: tuple[int, int, int, int]


@dataclass(frozen=True, slots=True)
class Udid:
    udid0: int
    udid1: int
    udid2: int

    def __str__(self) -> str:
        return f"{self.udid0}-{self.udid1}-{self.udid2}"


@dataclass(frozen=True, slots=True)
class ControllerInfo:
    """Id 21. gain_type 0 factory, 1 user; gains x1000."""

    gain_type: int
    kp: int
    ki: int
    kd: int


@dataclass(frozen=True, slots=True)
class FeedbackPacket:
    """Everything one feedback packet carried; absent sub-payloads are None.

    unknown_ids: ids this codec does not know (skipped by their declared length);
    bad_length_ids: known ids whose declared length was wrong (skipped likewise).
    """

    basic: BasicSensors | None = None
    docking_ir: DockingIr | None = None
    inertial: Inertial | None = None
    cliff_adc: CliffAdc | None = None
    current: MotorCurrent | None = None
    hardware_version: Version | None = None
    firmware_version: Version | None = None
    gyro: RawGyro | None = None
    gp_input: GpInput | None = None
    udid: Udid | None = None
    controller_info: ControllerInfo | None = None
    unknown_ids: tuple[int, ...] = field(default=())
    bad_length_ids: tuple[int, ...] = field(default=())
