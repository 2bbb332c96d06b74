"""Synthesises the simulated firmware's feedback packet from the plant's state (no I/O)."""

from __future__ import annotations

import math
import random
import struct
from dataclasses import dataclass, replace
from typing import Final

from drivers.kobuki.feedback import (
    BasicSensors,
    CliffAdc,
    DockingIr,
    FeedbackPacket,
    GpInput,
    Inertial,
    MotorCurrent,
    RawGyro,
)
from drivers.kobuki.protocol import (
    BATTERY_DV_PER_V,
    GYRO_DPS_PER_DIGIT,
    MAX_WHEEL_SPEED_MPS,
    TICKS_PER_METRE,
    Cliff,
)
from drivers.plant import PlantState

__all__ = ["SensorState", "SensorSynth"]

_CLIFF_FLOOR: Final = (1780, 2040, 1680)  # right, centre, left over a floor, as captured
_CLIFF_DROP: Final = 120
_CURRENT_TRIP: Final = 255  # 2.55 A: the largest value one byte of 10 mA holds
_GYRO_SAMPLES_EVERY: Final = 50  # every 50th packet carries 3 gyro samples, not 2
_CLIFF_SIDES: Final = (int(Cliff.RIGHT), int(Cliff.CENTRE), int(Cliff.LEFT))
_GYRO_AT: Final = 19  # where the gyro frame id sits among a packet's values (_sample)
_FIXED_VALUES: Final = 25  # the values of a packet besides its gyro samples


def _payload_struct(n_gyro: int) -> struct.Struct:
    """The synthesised payload with ``n_gyro`` samples, as encode_feedback lays it out
    (basic, docking IR, inertial, cliff, current, gyro, GP input), headers included."""
    return struct.Struct("<BBHBBBHHbbBBBB BBBBB BBhh3x BBHHH BBBB BBBB" + "hhh" * n_gyro
                         + "BBH4HHHH")


_PAYLOAD: Final = {n: _payload_struct(n) for n in (2, 3)}
_GPI_SPARE: Final = (4080, 0, 0)  # as encode_feedback writes them


@dataclass(frozen=True, slots=True)
class SensorState:
    """The switches and levels faults and the world can set."""

    bumper: int = 0
    wheel_drop: int = 0
    cliff: int = 0
    buttons: int = 0
    over_current: int = 0
    charger: int = 0
    battery_v: float = 16.1
    digital_in: int = 0x000F


def _i16(value: int) -> int:
    return max(-32768, min(32767, value))


class SensorSynth:
    """Keeps the firmware's counters (timestamp, gyro frame) and builds one packet per call."""

    def __init__(self, start: PlantState, *, seed: int, plant_wheel_base_m: float) -> None:
        self._rng = random.Random(seed)
        self._timestamp_ms = self._rng.randrange(0, 65536)
        self._left_offset = self._rng.randrange(0, 65536)
        self._right_offset = self._rng.randrange(0, 65536)
        self._gyro_frame = self._rng.randrange(0, 256)
        self._theta0 = start.pose.theta_rad
        self._prev_theta = start.pose.theta_rad
        self._packets = 0
        self._plant_wheel_base_m = plant_wheel_base_m
        self.rate_cdeg_s = 0.0
        """The heading rate of the latest packet, centi-degrees a second (unrounded)."""

    @property
    def timestamp_ms(self) -> int:
        return self._timestamp_ms

    def restamp(self, payload: bytes) -> None:
        """Take the timestamp of ``payload`` (one of ours, carried on since) as the latest."""
        self._timestamp_ms = int.from_bytes(payload[2:4], "little")

    def packet(self, state: PlantState, sensors: SensorState, dt_ms: int) -> FeedbackPacket:
        """The feedback for the plant state ``dt_ms`` after the previous packet."""
        v = self._sample(state, sensors, dt_ms)
        n_gyro = (len(v) - _FIXED_VALUES) // 3
        first = _GYRO_AT + 1
        gyro = tuple(tuple(v[i:i + 3]) for i in range(first, first + 3 * n_gyro, 3))
        return FeedbackPacket(
            basic=BasicSensors(*v[:12]),
            docking_ir=DockingIr(0, 0, 0),
            inertial=Inertial(v[12], v[13]),
            cliff_adc=CliffAdc(v[14], v[15], v[16]),
            current=MotorCurrent(v[17], v[18]),
            gyro=RawGyro(v[19], gyro),  # type: ignore[arg-type]
            gp_input=GpInput(v[-5], (v[-4], v[-3], v[-2], v[-1])),
        )

    def payload(self, state: PlantState, sensors: SensorState, dt_ms: int) -> bytes:
        """``encode_feedback(self.packet(...))``, packed by one precompiled Struct."""
        v = self._sample(state, sensors, dt_ms)
        n = (len(v) - _FIXED_VALUES) // 3
        return _PAYLOAD[n].pack(
            1, 15, *v[:12], 3, 3, 0, 0, 0, 4, 7, v[12], v[13], 5, 6, v[14], v[15], v[16],
            6, 2, v[17], v[18], 13, 2 + 6 * n, v[19], 3 * n, *v[20:20 + 3 * n],
            16, 16, *v[-5:], *_GPI_SPARE,
        )

    def _sample(self, state: PlantState, sensors: SensorState, dt_ms: int) -> tuple[int, ...]:
        """The packet's values: basic (12), inertial (2), cliff (3), current (2), gyro frame,
        gyro samples (3 each), digital in, analog in (4)."""
        below = self._below
        self._timestamp_ms = (self._timestamp_ms + dt_ms) & 0xFFFF
        self._packets += 1
        dt_s = max(dt_ms, 1) / 1000.0
        theta = state.pose.theta_rad
        rate_radps = (theta - self._prev_theta) / dt_s
        self._prev_theta = theta
        heading_deg = math.degrees(math.remainder(theta - self._theta0, 2.0 * math.pi))
        angle_cdeg = max(-18000, min(18000, round(heading_deg * 100.0)))
        self.rate_cdeg_s = math.degrees(rate_radps) * 100.0
        rate_cdeg = _i16(round(self.rate_cdeg_s))
        n_gyro = 3 if self._packets % _GYRO_SAMPLES_EVERY == 0 else 2
        z_raw = round(math.degrees(rate_radps) / GYRO_DPS_PER_DIGIT)
        gyro: list[int] = []
        for _ in range(n_gyro):
            gyro += (below(17) - 8, below(17) - 8, _i16(z_raw + below(7) - 3))
        frame_id = self._gyro_frame
        self._gyro_frame = (self._gyro_frame + n_gyro) & 0xFF
        left_pwm, right_pwm = self._pwm(state.left_mps), self._pwm(state.right_mps)
        tripped = sensors.over_current != 0
        left_enc = (self._left_offset + round(state.left_m * TICKS_PER_METRE)) & 0xFFFF
        right_enc = (self._right_offset + round(state.right_m * TICKS_PER_METRE)) & 0xFFFF
        battery_dv = max(0, min(255, round(sensors.battery_v * BATTERY_DV_PER_V)))
        cliff = [v + below(21) - 10 for v in _CLIFF_FLOOR]
        for i, side in enumerate(_CLIFF_SIDES):
            if sensors.cliff & side:
                cliff[i] = _CLIFF_DROP + below(21) - 10
        analog = (4060 + below(9) - 4, 4064 + below(9) - 4, 4062 + below(9) - 4,
                  4063 + below(9) - 4)
        return (self._timestamp_ms, sensors.bumper, sensors.wheel_drop, sensors.cliff,
                left_enc, right_enc, left_pwm, right_pwm, sensors.buttons, sensors.charger,
                battery_dv, sensors.over_current, angle_cdeg, rate_cdeg, *cliff,
                _CURRENT_TRIP if tripped else 1 + abs(left_pwm) // 10,
                _CURRENT_TRIP if tripped else 1 + abs(right_pwm) // 10,
                frame_id, *gyro, sensors.digital_in, *analog)

    def _below(self, n: int) -> int:
        """A uniform int in [0, n): what ``random.randint`` draws, without its checks
        (the same getrandbits rejection, so a seed gives the values it always gave)."""
        bits = n.bit_length()
        getrandbits = self._rng.getrandbits
        r = getrandbits(bits)
        while r >= n:
            r = getrandbits(bits)
        return r

    @staticmethod
    def _pwm(wheel_mps: float) -> int:
        return max(-100, min(100, round(100.0 * wheel_mps / MAX_WHEEL_SPEED_MPS)))


def with_replies(packet: FeedbackPacket, **replies: object) -> FeedbackPacket:
    """The packet with reply sub-payloads (versions, UDID, controller info) added."""
    return replace(packet, **replies)  # type: ignore[arg-type]
