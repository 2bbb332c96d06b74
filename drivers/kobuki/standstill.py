"""Whether the base's own feedback shows its wheels at rest since a stop was sent (no I/O)."""

from __future__ import annotations

from drivers.kobuki.layout import LEFT_ENCODER, LEFT_PWM, RIGHT_ENCODER, RIGHT_PWM
from drivers.kobuki.state import KobukiFeedback

__all__ = ["Standstill"]


class Standstill:
    """Confirms a stop from feedback; the driver's lock serialises access.

    Armed when a stop has been written; confirmed by two consecutive packets, both read
    after that write, with zero PWM on both motors and the same encoder counts (a packet
    read just after the write may predate the firmware executing it, the second cannot).
    Any non-zero command disarms it.
    """

    def __init__(self) -> None:
        self._since_s: float | None = None
        self._prev: tuple[int, int] | None = None
        self.confirmed = False

    @property
    def armed(self) -> bool:
        return self._since_s is not None

    def arm(self, stop_written_s: float) -> None:
        if self._since_s is None:
            self._since_s, self._prev, self.confirmed = stop_written_s, None, False

    def disarm(self) -> None:
        self._since_s, self._prev, self.confirmed = None, None, False

    def update(self, fb: KobukiFeedback) -> None:
        b = fb.basic
        basic = (b.timestamp_ms, b.bumper, b.wheel_drop, b.cliff, b.left_encoder,
                 b.right_encoder, b.left_pwm, b.right_pwm)  # fmt: skip
        self.update_values(basic, fb.received_s)

    def update_values(self, basic: tuple[int, ...], received_s: float) -> None:
        """As update(), from the basic sensors' values (drivers.kobuki.layout order)."""
        if self._since_s is None or received_s < self._since_s:
            return
        at_rest = basic[LEFT_PWM] == 0 and basic[RIGHT_PWM] == 0
        encoders = (basic[LEFT_ENCODER], basic[RIGHT_ENCODER])
        if at_rest and self._prev == encoders:
            self.confirmed = True
        self._prev = encoders if at_rest else None
