"""Seeded impairments of the simulated Motive stream: noise, dropouts, drops, reorders."""

from __future__ import annotations

import random
import threading
from dataclasses import dataclass
from enum import Enum

from drivers.hal import Pose2D

__all__ = ["Delivery", "FaultOptions", "Faults"]


@dataclass(frozen=True, slots=True)
class FaultOptions:
    """Stream impairments (all off by default).

    position_noise_m, angle_noise_rad: standard deviations of Gaussian noise on x, y, psi.
    dropout_probability: chance per frame that a tracking dropout (valid bit cleared, pose
    frozen) of dropout_duration_s starts. drop/duplicate/reorder_probability: chance per
    frame that it is not sent, sent twice, or held back and sent after the next frame.
    """

    position_noise_m: float = 0.0
    angle_noise_rad: float = 0.0
    dropout_probability: float = 0.0
    dropout_duration_s: float = 0.2
    drop_probability: float = 0.0
    duplicate_probability: float = 0.0
    reorder_probability: float = 0.0

    def __post_init__(self) -> None:
        for name in ("dropout_probability", "drop_probability", "duplicate_probability",
                     "reorder_probability"):  # fmt: skip
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {value}")
        if self.position_noise_m < 0.0 or self.angle_noise_rad < 0.0 or self.dropout_duration_s < 0:
            raise ValueError("noise levels and dropout_duration_s must be >= 0")


class Delivery(Enum):
    """What happens to one frame on the wire."""

    SEND = "send"
    DROP = "drop"
    DUPLICATE = "duplicate"
    REORDER = "reorder"


class Faults:
    """The random and commanded impairments, driven by one seeded generator (thread-safe)."""

    def __init__(self, options: FaultOptions, seed: int) -> None:
        self.options = options
        self._rng = random.Random(seed)
        self._lock = threading.Lock()
        self._dropout_until_s = -1.0
        self._silence_until_s = -1.0
        self.removed = False
        self.noise_enabled = True

    def dropout(self, now_s: float, duration_s: float) -> None:
        """Clear the valid bit for ``duration_s`` from ``now_s``."""
        with self._lock:
            self._dropout_until_s = max(self._dropout_until_s, now_s + duration_s)

    def silence(self, now_s: float, duration_s: float) -> None:
        """Send no frames for ``duration_s`` from ``now_s``."""
        with self._lock:
            self._silence_until_s = max(self._silence_until_s, now_s + duration_s)

    def tracking_valid(self, now_s: float) -> bool:
        """Whether the body is tracked in the frame at ``now_s`` (may start a random dropout)."""
        p = self.options.dropout_probability
        if not p:  # no random dropouts: one read of a float, no lock needed
            return now_s >= self._dropout_until_s
        with self._lock:
            if now_s >= self._dropout_until_s and self._rng.random() < p:
                self._dropout_until_s = now_s + self.options.dropout_duration_s
            return now_s >= self._dropout_until_s

    def silent(self, now_s: float) -> bool:
        """Whether frames are being withheld."""
        return now_s < self._silence_until_s

    def noisy(self, pose: Pose2D) -> Pose2D:
        """The pose with the configured Gaussian noise (unless noise is switched off)."""
        o = self.options
        if not self.noise_enabled or (o.position_noise_m == 0.0 and o.angle_noise_rad == 0.0):
            return pose
        with self._lock:
            g = self._rng.gauss
            return Pose2D(
                pose.x_m + g(0.0, o.position_noise_m),
                pose.y_m + g(0.0, o.position_noise_m),
                pose.theta_rad + g(0.0, o.angle_noise_rad),
            )

    def delivery(self) -> Delivery:
        """Draw the fate of the next frame."""
        o = self.options
        with self._lock:
            u = self._rng.random()
        if u < o.drop_probability:
            return Delivery.DROP
        u -= o.drop_probability
        if u < o.duplicate_probability:
            return Delivery.DUPLICATE
        u -= o.duplicate_probability
        if u < o.reorder_probability:
            return Delivery.REORDER
        return Delivery.SEND
