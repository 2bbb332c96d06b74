"""The pose filter: mocap frames fused with the motion the commands sent predict.

Between two frames the estimate moves as the unicycle driven by the commands in effect
(qbotd.control.command_history), so a moving robot is not lagged: only the model's error is left for
the measurement to correct. Each frame then pulls the estimate towards itself by a gain
from the two variances (a scalar Kalman update per channel: position, shared by x and y,
and heading): the model's variance grows by (speed error x interval)^2 per interval, the
frame's is its noise squared. An innovation beyond the glitch limits is skipped as a
single-frame glitch; after ``glitch_frames`` skipped frames in a row the mocap is right
(the robot was moved, or the model is wrong) and the estimate jumps to it.

Disabled, the estimate is the raw frame. The loop thread is the only user.
"""

from __future__ import annotations

import math

from qbotd.config.filter import FilterSection
from qbotd.control.command_history import CommandHistory

__all__ = ["PoseFilter"]


class PoseFilter:
    """The estimate (x_m, y_m, theta_rad) at ``stamp_s``, the newest frame used.

    section: the [filter] keys; history: the commands sent (shared with the predictor).
    """

    def __init__(self, section: FilterSection, history: CommandHistory) -> None:
        self._on = section.enabled
        self._r_pos = section.position_noise_m**2
        self._r_ang = section.angle_noise_rad**2
        self._q_pos = section.model_speed_error_mps**2
        self._q_ang = section.model_turn_error_radps**2
        self._gate_pos = section.glitch_position_m
        self._gate_ang = section.glitch_angle_rad
        self._max_skips = section.glitch_frames
        self._history = history
        self.valid = False
        self.x_m = self.y_m = self.theta_rad = 0.0
        self.stamp_s = -math.inf
        # The model's pose at stamp_s and the trigonometry of both headings, kept per frame
        # so carrying the estimate to any moment is one lookup (pose_at).
        self._anchor = (0.0, 0.0, 0.0)
        self._trig = (1.0, 0.0, 1.0, 0.0)  # cos, sin of the anchor's, then the estimate's
        self._p_pos = self._p_ang = 0.0
        self._skips = 0
        self.glitches = 0  # frames skipped as glitches since the daemon started

    def reset(self) -> None:
        """Forget the estimate: the next frame starts it afresh."""
        self.valid = False
        self.stamp_s = -math.inf
        self._skips = 0

    def pose_at(self, t_s: float) -> tuple[float, float, float]:
        """The estimate carried by the model from its stamp to ``t_s``."""
        return self._carry(self._history.at(t_s))

    def _carry(self, model: tuple[float, float, float]) -> tuple[float, float, float]:
        bx, by, bth = model
        ax, ay, ath = self._anchor
        ca, sa, c, s = self._trig
        dx, dy = bx - ax, by - ay
        fwd, left = ca * dx + sa * dy, -sa * dx + ca * dy
        return (
            self.x_m + c * fwd - s * left,
            self.y_m + s * fwd + c * left,
            self.theta_rad + (bth - ath),
        )

    def update(self, x_m: float, y_m: float, theta_rad: float, stamp_s: float) -> None:
        """Fuse one mocap frame true at ``stamp_s`` (monotonic)."""
        if not (self._on and self.valid):
            self._skips = 0
            self._set(x_m, y_m, theta_rad, stamp_s, p=(self._r_pos, self._r_ang))
            return
        dt = stamp_s - self.stamp_s
        model = self._history.at(stamp_s)
        px, py, pth = self._carry(model)
        p_pos = self._p_pos + self._q_pos * dt * dt
        p_ang = self._p_ang + self._q_ang * dt * dt
        ix, iy, ith = x_m - px, y_m - py, theta_rad - pth
        if math.hypot(ix, iy) > self._gate_pos or abs(ith) > self._gate_ang:
            self._skips += 1
            self.glitches += 1
            if self._skips > self._max_skips:  # not a glitch: the mocap is right
                self._skips = 0
                self._set(x_m, y_m, theta_rad, stamp_s, p=(self._r_pos, self._r_ang), model=model)
            else:  # the model carries the estimate over the glitch
                self._set(px, py, pth, stamp_s, p=(p_pos, p_ang), model=model)
            return
        self._skips = 0
        k_pos = p_pos / (p_pos + self._r_pos)
        k_ang = p_ang / (p_ang + self._r_ang)
        self._set(
            px + k_pos * ix, py + k_pos * iy, pth + k_ang * ith, stamp_s,
            p=((1.0 - k_pos) * p_pos, (1.0 - k_ang) * p_ang), model=model,
        )  # fmt: skip

    def _set(
        self,
        x_m: float,
        y_m: float,
        theta_rad: float,
        stamp_s: float,
        *,
        p: tuple[float, float],
        model: tuple[float, float, float] | None = None,
    ) -> None:
        """The estimate at ``stamp_s``, its variances ``p``, the model's pose then (``model``)."""
        self.x_m, self.y_m, self.theta_rad, self.stamp_s = x_m, y_m, theta_rad, stamp_s
        self._p_pos, self._p_ang = p
        anchor = self._anchor = self._history.at(stamp_s) if model is None else model
        self._trig = (
            math.cos(anchor[2]),
            math.sin(anchor[2]),
            math.cos(theta_rad),
            math.sin(theta_rad),
        )
        self.valid = True
