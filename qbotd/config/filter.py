"""[filter]: the pose filter's noise model and glitch limits (qbotd.control.pose_filter).

The filter's process model is the unicycle driven by the commands sent
(qbotd.control.command_history), so it does not lag a moving robot; these keys say how far
to trust each side. The
measurement noises are the mocap's (standard deviations of one frame); the model errors
are how far the robot's speed and turn rate may be from what the model believes over one
interval between frames; an innovation beyond a glitch limit is a glitch and skipped,
unless ``glitch_frames`` frames in a row disagree, when the filter believes the mocap.
"""

from __future__ import annotations

from dataclasses import dataclass

from qbotd.config.errors import require as _require

__all__ = ["FilterSection"]


@dataclass(frozen=True)
class FilterSection:
    """[filter]: enabled (false: the raw mocap pose is the estimate, no gating);
    position_noise_m, angle_noise_rad: one mocap frame's noise (std);
    model_speed_error_mps, model_turn_error_radps: the model's speed and turn-rate error
    (std) between frames; glitch_position_m, glitch_angle_rad: innovation limits;
    glitch_frames: how many frames in a row may be skipped before the mocap is believed;
    model_coast_s: a gap in the mocap up to this long is bridged by the command model
    (with latency compensation on), a longer one coasts on odometry (0: always odometry)."""

    enabled: bool = True
    position_noise_m: float = 0.001
    angle_noise_rad: float = 0.005
    model_speed_error_mps: float = 0.02
    model_turn_error_radps: float = 0.05
    glitch_position_m: float = 0.05
    glitch_angle_rad: float = 0.2
    glitch_frames: int = 5
    model_coast_s: float = 0.2

    def check(self, key: str) -> None:
        """Validate the values."""
        for name in ("position_noise_m", "angle_noise_rad"):
            _require(0.0 < getattr(self, name) <= 0.1, f"{key}.{name}", "must be in (0, 0.1]")
        for name in ("model_speed_error_mps", "model_turn_error_radps"):
            _require(0.0 < getattr(self, name) <= 10.0, f"{key}.{name}", "must be in (0, 10]")
        _require(
            0.0 < self.glitch_position_m <= 10.0, f"{key}.glitch_position_m", "must be in (0, 10] m"
        )
        _require(
            0.0 < self.glitch_angle_rad <= 6.3, f"{key}.glitch_angle_rad", "must be in (0, 6.3] rad"
        )
        _require(0 <= self.glitch_frames <= 1000, f"{key}.glitch_frames", "must be in [0, 1000]")
        _require(0.0 <= self.model_coast_s <= 1.0, f"{key}.model_coast_s", "must be in [0, 1] s")
