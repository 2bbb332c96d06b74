"""Whether the base's own feedback shows its wheels at rest since a stop was sent (no I/O)."""

from __future__ import annotations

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
        if self._since_s is None or fb.received_s < self._since_s:
            return
        at_rest = fb.left_pwm == 0 and fb.right_pwm == 0
        encoders = (fb.left_encoder, fb.right_encoder)
        if at_rest and self._prev == encoders:
            self.confirmed = True
        self._prev = encoders if at_rest else None
