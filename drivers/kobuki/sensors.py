"""Synthesises the simulated firmware's feedback packet from the plant's state (no I/O)."""

from __future__ import annotations

import math
import random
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

    @property
    def timestamp_ms(self) -> int:
        return self._timestamp_ms

    def packet(self, state: PlantState, sensors: SensorState, dt_ms: int) -> FeedbackPacket:
        """The feedback for the plant state ``dt_ms`` after the previous packet."""
        rng = self._rng
        self._timestamp_ms = (self._timestamp_ms + dt_ms) & 0xFFFF
        self._packets += 1
        dt_s = max(dt_ms, 1) / 1000.0
        theta = state.pose.theta_rad
        rate_radps = (theta - self._prev_theta) / dt_s
        self._prev_theta = theta
        heading_deg = math.degrees(math.remainder(theta - self._theta0, 2.0 * math.pi))
        angle_cdeg = max(-18000, min(18000, round(heading_deg * 100.0)))
        rate_cdeg = _i16(round(math.degrees(rate_radps) * 100.0))
        n_gyro = 3 if self._packets % _GYRO_SAMPLES_EVERY == 0 else 2
        z_raw = round(math.degrees(rate_radps) / GYRO_DPS_PER_DIGIT)
        gyro = RawGyro(
            self._gyro_frame,
            tuple((rng.randint(-8, 8), rng.randint(-8, 8), _i16(z_raw + rng.randint(-3, 3)))
                  for _ in range(n_gyro)),
        )
        self._gyro_frame = (self._gyro_frame + n_gyro) & 0xFF
        left_pwm, right_pwm = self._pwm(state.left_mps), self._pwm(state.right_mps)
        tripped = sensors.over_current != 0
        basic = BasicSensors(
            timestamp_ms=self._timestamp_ms,
            bumper=sensors.bumper,
            wheel_drop=sensors.wheel_drop,
            cliff=sensors.cliff,
            left_encoder=(self._left_offset + round(state.left_m * TICKS_PER_METRE)) & 0xFFFF,
            right_encoder=(self._right_offset + round(state.right_m * TICKS_PER_METRE)) & 0xFFFF,
            left_pwm=left_pwm,
            right_pwm=right_pwm,
            buttons=sensors.buttons,
            charger=sensors.charger,
            battery_dv=max(0, min(255, round(sensors.battery_v * BATTERY_DV_PER_V))),
            over_current=sensors.over_current,
        )
        cliff = [v + rng.randint(-10, 10) for v in _CLIFF_FLOOR]
        for i, side in enumerate((Cliff.RIGHT, Cliff.CENTRE, Cliff.LEFT)):
            if sensors.cliff & side:
                cliff[i] = _CLIFF_DROP + rng.randint(-10, 10)
        current = MotorCurrent(
            _CURRENT_TRIP if tripped else 1 + abs(left_pwm) // 10,
            _CURRENT_TRIP if tripped else 1 + abs(right_pwm) // 10,
        )
        analog = (4060 + rng.randint(-4, 4), 4064 + rng.randint(-4, 4),
                  4062 + rng.randint(-4, 4), 4063 + rng.randint(-4, 4))
        return FeedbackPacket(
            basic=basic,
            docking_ir=DockingIr(0, 0, 0),
            inertial=Inertial(angle_cdeg, rate_cdeg),
            cliff_adc=CliffAdc(*cliff),
            current=current,
            gyro=gyro,
            gp_input=GpInput(sensors.digital_in, analog),
        )

    @staticmethod
    def _pwm(wheel_mps: float) -> int:
        return max(-100, min(100, round(100.0 * wheel_mps / MAX_WHEEL_SPEED_MPS)))


def with_replies(packet: FeedbackPacket, **replies: object) -> FeedbackPacket:
    """The packet with reply sub-payloads (versions, UDID, controller info) added."""
    return replace(packet, **replies)  # type: ignore[arg-type]
