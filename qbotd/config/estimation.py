"""[control]: how the law treats time: latency compensation and the actuation latency.

The law acts on the state predicted to the moment its command takes effect (issue 11;
ARCHITECTURE.md, section 3): from the pose's own stamp forward by its age plus
``actuation_latency_s``, by the unicycle driven by the commands already sent, with u*, x*
and K taken at trajectory time t + ``actuation_latency_s`` (qbotd.control.estimate). Off, the law
acts on the (filtered) pose at its stamp and at t, as before issue 11.
``actuation_latency_s`` is also the pose filter's belief of when a command acts
(qbotd.control.pose_filter), whichever the switch.
``qbotd calibrate`` measures ``actuation_latency_s`` and writes it here.
"""

from __future__ import annotations

from dataclasses import dataclass

from qbotd.config.errors import require as _require

__all__ = ["ControlSection"]


@dataclass(frozen=True)
class ControlSection:
    """[control]: latency_compensation turns the prediction on (default) or off (to compare);
    actuation_latency_s: from a command's send to the wheels acting on it, s."""

    latency_compensation: bool = True
    actuation_latency_s: float = 0.0

    def check(self, key: str) -> None:
        """Validate the values."""
        _require(
            0.0 <= self.actuation_latency_s <= 1.0,
            f"{key}.actuation_latency_s",
            "must be in [0, 1] s",
        )
