"""A driver from outside the repository, as a package would ship it: a pure-Python unicycle
base and the pose source that measures it (tests/drivers/test_outside_package.py installs
it into a temporary directory with a ``qbotd.drivers`` entry point and runs the daemon on it).

URL ``unicycle:?bump_after=S&silent_after=S&stale_after=S``, each counted from the first
moving command: a bumper event, a base that stops answering, a pose that stops updating.
Options (``[unicycle]``): ``log``, where ``close()`` writes the commands as JSON.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

from drivers.driver_url import DriverUrl
from drivers.hal import (
    Base,
    BaseEvent,
    BaseEventKind,
    BaseHealth,
    DriveCommand,
    Odometry,
    Pose2D,
    PoseSample,
    PoseSource,
    PoseSourceBase,
)
from drivers.registry import DriverContext, DriverSpec

_HALF_AXLE_M = 0.1175


class UnicycleBase:
    """Integrates (v, omega) exactly on every call; loop thread only."""

    def __init__(self, url: DriverUrl, options: Mapping[str, Any], context: DriverContext) -> None:
        self._after = {k: float(url.query.get(k, "inf")) for k in ("bump_after", "silent_after")}
        self._log_path = str(options["log"])
        self._clock = context.clock
        self._t = self._clock()
        self.pose = Pose2D(0.4, 0.0, math.pi / 2)
        self._wheels = (0.0, 0.0)
        self._u = (0.0, 0.0)
        self.moving_since: float | None = None
        self._bumped = False
        self.commands: list[tuple[float, float, float]] = []
        self.marks: dict[str, float] = {}

    def _advance(self) -> float:
        now = self._clock()
        dt, self._t = now - self._t, now
        (v, w), p = self._u, self.pose
        self.pose = Pose2D(p.x_m + v * math.cos(p.theta_rad) * dt,
                           p.y_m + v * math.sin(p.theta_rad) * dt, p.theta_rad + w * dt)  # fmt: skip
        left, right = self._wheels
        self._wheels = (left + (v - w * _HALF_AXLE_M) * dt, right + (v + w * _HALF_AXLE_M) * dt)
        return now

    def _since_moving(self, now: float) -> float:
        return -math.inf if self.moving_since is None else now - self.moving_since

    def command(self, cmd: DriveCommand) -> None:
        now = self._advance()
        self._u = (cmd.v_mps, cmd.omega_radps)
        self.commands.append((now, cmd.v_mps, cmd.omega_radps))
        if self.moving_since is None and (cmd.v_mps or cmd.omega_radps):
            self.moving_since = now

    def stop(self) -> None:
        self.command(DriveCommand(0.0, 0.0))

    def stopped(self) -> bool:
        return self._u == (0.0, 0.0)

    def close(self) -> None:
        self.stop()
        with open(self._log_path, "w") as f:
            json.dump({"commands": self.commands, "marks": self.marks,
                       "moving_since": self.moving_since}, f)  # fmt: skip

    def odometry(self) -> Odometry:
        now = self._advance()
        return Odometry(self.pose, *self._u, *self._wheels, now)

    def events(self) -> list[BaseEvent]:
        now = self._clock()
        if not self._bumped and self._since_moving(now) >= self._after["bump_after"]:
            self._bumped = True
            self.marks["bump"] = now
            return [BaseEvent(BaseEventKind.BUMPER_PRESSED, now, "front")]
        return []

    def health(self) -> BaseHealth:
        now = self._clock()
        silent_s = self._since_moving(now) - self._after["silent_after"]
        if silent_s <= 0.0:
            return BaseHealth(True, True, 0.0, "")
        self.marks.setdefault("silent", now - silent_s)
        return BaseHealth(True, True, silent_s, "")

    def silence(self) -> BaseHealth:
        return self.health()


class UnicyclePose(PoseSourceBase):
    """The unicycle's pose, until ``stale_after``: then the last sample, ageing."""

    def __init__(self, url: DriverUrl, base: UnicycleBase) -> None:
        self._stale_after_s = float(url.query.get("stale_after", "inf"))
        self._base = base
        self._last: PoseSample | None = None

    def latest(self) -> PoseSample | None:
        now = self._base._clock()
        if self._last is None or self._base._since_moving(now) < self._stale_after_s:
            self._last = PoseSample(self._base.pose, now, now)
        else:
            self._base.marks.setdefault("stale", now)
        return self._last


def _open_base(url: DriverUrl, options: Mapping[str, Any], context: DriverContext) -> Base:
    return UnicycleBase(url, options, context)


def _open_pose(
    url: DriverUrl, options: Mapping[str, Any], context: DriverContext, base: Base
) -> PoseSource:
    if not isinstance(base, UnicycleBase):
        raise url.error("needs the unicycle as the base")
    return UnicyclePose(url, base)


def driver() -> DriverSpec:
    """The entry point: the ``unicycle`` scheme, base and pose source."""
    return DriverSpec("unicycle", open_base=_open_base, open_pose=_open_pose,
                      section="unicycle", paired=True, about="a pure-Python unicycle")  # fmt: skip
