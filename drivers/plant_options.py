"""PlantOptions: the in-process plant's options (the config's ``[plant]``), in SI units.

The in-process plant (``plant:``, ``qbotd simulate``) takes all but ``bump_period_s``;
``qbotd sim`` hands every key to the world simulator as the flag of the same name, a flag
winning over its key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from drivers.options import require

__all__ = ["PlantOptions"]


@dataclass(frozen=True)
class PlantOptions:
    """[plant]: the simulated robot's start and imperfections."""

    start_pose: tuple[float, float, float] = (0.4, 0.0, math.pi / 2)
    forward_speed_scale: float = 1.0
    omega_scale: float = 1.0
    actuation_latency_s: float = 0.0
    start_delay_s: float = 0.0
    pose_noise_m: float = 0.0
    angle_noise_rad: float = 0.0
    drop_fraction: float = 0.0
    bump_period_s: float = 0.0
    seed: int = 0

    def check(self, key: str) -> None:
        """Validate the values."""
        for name in ("forward_speed_scale", "omega_scale"):
            require(0.0 < getattr(self, name) <= 2.0, f"{key}.{name}", "must be in (0, 2]")
        for name in ("actuation_latency_s", "start_delay_s", "pose_noise_m", "angle_noise_rad",
                     "bump_period_s"):  # fmt: skip
            require(getattr(self, name) >= 0.0, f"{key}.{name}", "must be >= 0")
        require(0.0 <= self.drop_fraction < 1.0, f"{key}.drop_fraction",
                "must be in [0, 1) (the share of mocap frames lost)")  # fmt: skip
        require(self.seed >= 0, f"{key}.seed", f"must be >= 0 (a numpy seed), got {self.seed}")
