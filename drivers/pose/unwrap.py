"""An angle unwrapper for wrapped headings that arrive with gaps and during fast spins."""

from __future__ import annotations

import math
from typing import Final

from drivers.pose.projection import wrap_angle

__all__ = ["AngleUnwrapper"]

TWO_PI: Final = 2.0 * math.pi


class AngleUnwrapper:
    """Turns wrapped angles in (-pi, pi] into a continuous angle.

    Each sample goes on the branch nearest a prediction: the previous unwrapped angle plus
    a filtered turn rate times the time since it (so a spin through a gap of dropped
    frames keeps its branch). The first sample after ``reset`` goes on the branch nearest
    ``reference_rad`` (e.g. the nominal heading at the start of a run).

    max_rate_radps: the largest plausible turn rate; rate estimates are clamped to it, and a
    gap longer than pi / max_rate_radps (where no branch choice can be trusted) is counted
    in ``ambiguous_gaps``. rate_gain: weight of each new rate measurement (0..1].
    max_prediction_s: the prediction never extrapolates further than this.
    """

    def __init__(
        self,
        *,
        reference_rad: float = 0.0,
        max_rate_radps: float = 5.0 * math.pi,
        rate_gain: float = 0.3,
        max_prediction_s: float = 0.25,
    ) -> None:
        if not max_rate_radps > 0.0:
            raise ValueError(f"max_rate_radps must be > 0, got {max_rate_radps}")
        if not 0.0 < rate_gain <= 1.0:
            raise ValueError(f"rate_gain must be in (0, 1], got {rate_gain}")
        self.max_rate_radps = max_rate_radps
        self._rate_gain = rate_gain
        self._max_prediction_s = max_prediction_s
        self.ambiguous_gaps = 0
        self._reference_rad = reference_rad
        self._last_rad: float | None = None
        self._last_s = 0.0
        self._rate_radps = 0.0

    def reset(self, reference_rad: float) -> None:
        """Forget the history; the next sample starts on the branch nearest ``reference_rad``."""
        if not math.isfinite(reference_rad):
            raise ValueError("reference_rad must be finite")
        self._reference_rad = reference_rad
        self._last_rad = None
        self._rate_radps = 0.0

    @property
    def angle_rad(self) -> float | None:
        """The latest unwrapped angle, None before the first sample."""
        return self._last_rad

    @property
    def rate_radps(self) -> float:
        """The filtered turn-rate estimate."""
        return self._rate_radps

    def update(self, wrapped_rad: float, t_s: float) -> float:
        """The unwrapped angle of a wrapped sample taken at ``t_s`` (seconds, monotonic)."""
        if self._last_rad is None:
            unwrapped = self._reference_rad + wrap_angle(wrapped_rad - self._reference_rad)
            self._last_rad, self._last_s = unwrapped, t_s
            return unwrapped
        dt_s = max(0.0, t_s - self._last_s)
        if dt_s * self.max_rate_radps > math.pi:
            self.ambiguous_gaps += 1
        predicted = self._last_rad + self._rate_radps * min(dt_s, self._max_prediction_s)
        unwrapped = predicted + wrap_angle(wrapped_rad - predicted)
        if dt_s > 0.0:
            measured = (unwrapped - self._last_rad) / dt_s
            limit = self.max_rate_radps
            measured = max(-limit, min(limit, measured))
            gain = self._rate_gain if dt_s < self._max_prediction_s else 1.0
            self._rate_radps += gain * (measured - self._rate_radps)
        self._last_rad, self._last_s = unwrapped, t_s
        return unwrapped
