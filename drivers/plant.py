"""A differential-drive plant: the simulated robot that every simulator moves.

The kobuki firmware simulator commands its wheels, the Motive simulator reads its pose,
and the world simulator puts one instance behind both. It is thread-safe: one thread may
step it while others command or read it. Given a ``clock`` it steps itself instead: every
command and every read first advances it to ``clock()``, so a real-time simulator needs
no thread waking hundreds of times a second to step it (the integration is exact for
piecewise-constant wheel speeds, so when it is stepped does not change where it goes).

Model: each wheel follows its commanded speed (saturated at ``max_wheel_speed_mps``)
after a pure ``actuation_latency_s`` delay; the body moves as a unicycle with
``v = forward_speed_scale * (v_l + v_r) / 2`` and
``omega = omega_scale * (v_r - v_l) / wheel_base_m``, integrated exactly over each step
(constant velocities within a step). The forward speed scale models the thesis's
calibration error (its robot drove wider circles than commanded), the turn-rate scale a
wrong effective axle; ``start_delay_s`` models the base that starts moving late after the first
non-zero command.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from drivers.hal import Pose2D

__all__ = ["DiffDrivePlant", "PlantParams", "PlantState"]


@dataclass(frozen=True, slots=True)
class PlantParams:
    """Physical parameters of the simulated base.

    wheel_base_m: distance between the wheel contact points.
    max_wheel_speed_mps: each wheel saturates at this speed.
    forward_speed_scale: actual forward speed over commanded (1.0 is a perfect base).
    omega_scale: actual turn rate over commanded (1.0 is a perfect base).
    actuation_latency_s: delay between a wheel command and its effect.
    start_delay_s: after the first non-zero command the wheels stay still this long.
    """

    wheel_base_m: float = 0.235
    max_wheel_speed_mps: float = 0.7
    forward_speed_scale: float = 1.0
    actuation_latency_s: float = 0.0
    start_delay_s: float = 0.0
    omega_scale: float = 1.0

    def __post_init__(self) -> None:
        if not self.wheel_base_m > 0.0:
            raise ValueError(f"wheel_base_m must be > 0, got {self.wheel_base_m}")
        if not self.max_wheel_speed_mps > 0.0:
            raise ValueError(f"max_wheel_speed_mps must be > 0, got {self.max_wheel_speed_mps}")
        if not self.forward_speed_scale > 0.0:
            raise ValueError(f"forward_speed_scale must be > 0, got {self.forward_speed_scale}")
        if not self.omega_scale > 0.0:
            raise ValueError(f"omega_scale must be > 0, got {self.omega_scale}")
        if self.actuation_latency_s < 0.0 or self.start_delay_s < 0.0:
            raise ValueError("actuation_latency_s and start_delay_s must be >= 0")


@dataclass(frozen=True, slots=True)
class PlantState:
    """A snapshot of the plant.

    time_s: the plant's own clock (sum of the steps).
    pose: the true pose in the world frame; theta_rad is continuous (not wrapped).
    left_m, right_m: distance each wheel has rolled since creation (signed).
    left_mps, right_mps: wheel speeds in effect now.
    """

    time_s: float
    pose: Pose2D
    left_m: float
    right_m: float
    left_mps: float
    right_mps: float

    @property
    def v_mps(self) -> float:
        """Forward speed of the axle centre (before the forward-speed scale)."""
        return 0.5 * (self.left_mps + self.right_mps)


class DiffDrivePlant:
    """A thread-safe differential-drive robot with exact unicycle integration.

    clock: if given (e.g. ``time.monotonic``), the plant is self-clocked: it advances to
    ``clock()`` before every command and read, and ``step`` is refused (one owner of time);
    then ``clock_origin_s + state().time_s`` is the state's time on that clock.
    """

    def __init__(
        self,
        params: PlantParams | None = None,
        *,
        pose: Pose2D | None = None,
        clock: Callable[[], float] | None = None,
    ) -> None:
        self.params = params or PlantParams()
        start = pose or Pose2D(0.0, 0.0, 0.0)
        self._clock = clock
        self._clock_s = clock() if clock is not None else 0.0
        self.clock_origin_s = self._clock_s  # never changes: the clock at plant time 0
        self._lock = threading.Lock()
        self._time_s = 0.0
        self._x_m, self._y_m, self._theta_rad = start.x_m, start.y_m, start.theta_rad
        self._left_m = 0.0
        self._right_m = 0.0
        self._wheels_mps = (0.0, 0.0)
        self._pending: deque[tuple[float, tuple[float, float]]] = deque()
        self._moving_from_s: float | None = None

    def command_wheels(self, left_mps: float, right_mps: float) -> None:
        """Command both wheel speeds; they saturate and take effect after the latency."""
        limit = self.params.max_wheel_speed_mps
        if not (math.isfinite(left_mps) and math.isfinite(right_mps)):
            left_mps = right_mps = 0.0
        wheels = (max(-limit, min(limit, left_mps)), max(-limit, min(limit, right_mps)))
        with self._lock:
            self._catch_up()
            if self._moving_from_s is None and wheels != (0.0, 0.0):
                self._moving_from_s = self._time_s + self.params.start_delay_s
            self._pending.append((self._time_s + self.params.actuation_latency_s, wheels))

    def command_body(self, v_mps: float, omega_radps: float) -> None:
        """Command a body velocity, converted to wheel speeds with this plant's wheel base."""
        half = 0.5 * omega_radps * self.params.wheel_base_m
        self.command_wheels(v_mps - half, v_mps + half)

    def reset(self, pose: Pose2D) -> None:
        """Put the robot at ``pose`` and stop it (the wheel distances keep counting)."""
        with self._lock:
            self._catch_up()
            self._x_m, self._y_m, self._theta_rad = pose.x_m, pose.y_m, pose.theta_rad
            self._pending.clear()
            self._wheels_mps = (0.0, 0.0)
            self._moving_from_s = None

    def step(self, dt_s: float) -> PlantState:
        """Advance the plant by ``dt_s`` seconds and return the new state."""
        if not dt_s >= 0.0:
            raise ValueError(f"dt_s must be >= 0, got {dt_s}")
        if self._clock is not None:
            raise RuntimeError("a self-clocked plant steps itself; read state() instead")
        with self._lock:
            self._step(dt_s)
            return self._snapshot()

    def state(self) -> PlantState:
        """The current state (a self-clocked plant first advances to its clock's now)."""
        with self._lock:
            self._catch_up()
            return self._snapshot()

    def _catch_up(self) -> None:
        """With a clock, advance to its now (called with the lock held)."""
        if self._clock is None:
            return
        now_s = self._clock()
        if now_s > self._clock_s:
            self._step(now_s - self._clock_s)
            self._clock_s = now_s

    def _step(self, dt_s: float) -> None:
        end_s = self._time_s + dt_s
        # Apply the commands that fall due inside this step at their own times.
        while self._pending and self._pending[0][0] <= end_s:
            due_s, wheels = self._pending.popleft()
            self._advance(max(0.0, due_s - self._time_s))
            self._wheels_mps = wheels
        self._advance(end_s - self._time_s)

    def _advance(self, dt_s: float) -> None:
        if dt_s <= 0.0:
            return
        start_s = self._time_s
        self._time_s += dt_s
        if self._moving_from_s is None or self._time_s <= self._moving_from_s:
            return
        dt_s = min(dt_s, self._time_s - max(start_s, self._moving_from_s))
        left_mps, right_mps = self._wheels_mps
        params = self.params
        # The forward-speed error acts on the common mode only (a wrong wheel radius on both
        # sides), the turn-rate error on the differential mode only (a wrong effective axle).
        v_mps = params.forward_speed_scale * 0.5 * (left_mps + right_mps)
        omega_radps = params.omega_scale * (right_mps - left_mps) / params.wheel_base_m
        self._left_m += (v_mps - 0.5 * omega_radps * self.params.wheel_base_m) * dt_s
        self._right_m += (v_mps + 0.5 * omega_radps * self.params.wheel_base_m) * dt_s
        dtheta = omega_radps * dt_s
        if abs(dtheta) < 1e-9:
            heading = self._theta_rad + 0.5 * dtheta
            self._x_m += v_mps * dt_s * math.cos(heading)
            self._y_m += v_mps * dt_s * math.sin(heading)
        else:
            radius_m = v_mps / omega_radps
            theta_next = self._theta_rad + dtheta
            self._x_m += radius_m * (math.sin(theta_next) - math.sin(self._theta_rad))
            self._y_m -= radius_m * (math.cos(theta_next) - math.cos(self._theta_rad))
        self._theta_rad += dtheta

    def _snapshot(self) -> PlantState:
        moving = self._moving_from_s is not None and self._time_s > self._moving_from_s
        left_mps, right_mps = self._wheels_mps if moving else (0.0, 0.0)
        return PlantState(
            time_s=self._time_s,
            pose=Pose2D(self._x_m, self._y_m, self._theta_rad),
            left_m=self._left_m,
            right_m=self._right_m,
            left_mps=left_mps,
            right_mps=right_mps,
        )
