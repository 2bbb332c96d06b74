"""Config sections of the control loop: [daemon], [run], [start_gate], [safety]."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from qbotd.config import words
from qbotd.config.errors import ConfigError
from qbotd.config.errors import require as _require
from qbotd.config.words import require_word

if TYPE_CHECKING:
    from qbotd.config.words import GateKind, RegionLookup, StartOn
else:  # the loader coerces by runtime type (qbotd.config.words)
    GateKind = RegionLookup = StartOn = str

__all__ = ["DaemonSection", "RunSection", "SafetySection", "StartGateSection"]

# The robot id is one chunk of every zenoh key (qbot/<id>/state) and part of recording file
# names: zenoh forbids '/', '*', '$', '#' and '?' in a chunk, and qbotd.telemetry.keys allows
# exactly this (tests/daemon/test_config.py checks the two agree).
_ROBOT_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")


@dataclass(frozen=True)
class DaemonSection:
    """[daemon]: identity and loop scheduling."""

    robot_id: str = "qbot"
    rate_hz: float = 100.0
    # 0: no spinning. A spin tail only pays on a core reserved for the loop (isolated, and
    # the daemon under SCHED_FIFO); elsewhere it steals CPU from the drivers' threads and
    # made runs under load worse (deploy/SYSTEMD.md, "Busy-wait tail").
    busy_wait_s: float = 0.0
    # Wake this long before each deadline and run the tick's read-only path once, so the
    # tick itself runs on warm caches (a 10 ms sleep lets them go cold: on the shared VM
    # the tick costs 10-20 times its back-to-back time). 0: off. qbotd.runtime.loop.
    warm_lead_s: float = 0.0008
    realtime_priority: int = 0
    cpu_affinity: tuple[int, ...] = ()
    lock_memory: bool = False
    overrun_streak: int = 10

    def check(self, key: str) -> None:
        """Validate the values."""
        shown = self.robot_id if len(self.robot_id) <= 40 else f"{self.robot_id[:40]}..."
        _require(
            _ROBOT_ID.fullmatch(self.robot_id) is not None,
            f"{key}.robot_id",
            "must be 1-64 ASCII letters, digits, '_', '.' or '-', starting with a letter or "
            f"digit (one zenoh key chunk), got {shown!r} ({len(self.robot_id)} characters)",
        )
        _require(0.0 < self.rate_hz <= 1000.0, f"{key}.rate_hz", "must be in (0, 1000]")
        _require(
            0.0 <= self.busy_wait_s < 1.0 / self.rate_hz,
            f"{key}.busy_wait_s",
            "must be >= 0 and below one period",
        )
        _require(
            0.0 <= self.warm_lead_s <= 0.5 / self.rate_hz,
            f"{key}.warm_lead_s",
            "must be >= 0 (0: off) and at most half a period",
        )
        _require(
            0 <= self.realtime_priority <= 99, f"{key}.realtime_priority", "must be 0 (off) to 99"
        )
        _require(self.overrun_streak >= 1, f"{key}.overrun_streak", "must be >= 1")


@dataclass(frozen=True)
class RunSection:
    """[run]: the gain table, input corrections and when trajectory time starts."""

    table: str = "builtin:circle_r0.5_T9"
    v_correction: float = 1.0
    omega_correction: float = 1.0
    start_on: StartOn = "motion"
    motion_threshold_m: float = 0.002
    motion_timeout_s: float = 5.0
    autostart: bool = False
    # an autostart refused for want of a fresh pose (a stall as the first poses came) is
    # tried again, every 0.1 s, for this long after the first try (qbotd.runtime.autostart)
    autostart_retry_s: float = 2.0
    max_duration_s: float = 0.0
    max_wheel_speed_mps: float = 0.7
    wheel_base_m: float = 0.235
    path_floor_m: float = 0.1  # the summary's odometer counts steps of at least this (noise)
    # a timed start (start command's ``at``) this far ahead at most; one further is refused
    max_start_delay_s: float = 60.0

    def check(self, key: str) -> None:
        """Validate the values."""
        _require(0.0 < self.path_floor_m <= 1.0, f"{key}.path_floor_m", "must be in (0, 1] m")
        _require(0.0 < self.v_correction <= 2.0, f"{key}.v_correction", "must be in (0, 2]")
        _require(0.0 < self.omega_correction <= 2.0, f"{key}.omega_correction", "must be in (0, 2]")
        require_word(self.start_on, f"{key}.start_on", words.StartOn)
        _require(self.motion_threshold_m > 0.0, f"{key}.motion_threshold_m", "must be > 0")
        _require(self.motion_timeout_s > 0.0, f"{key}.motion_timeout_s", "must be > 0")
        _require(0.0 <= self.autostart_retry_s <= 60.0, f"{key}.autostart_retry_s",
                 "must be in [0, 60] s (0: one try)")  # fmt: skip
        _require(
            self.max_duration_s >= 0.0, f"{key}.max_duration_s", "must be >= 0 (0: whole table)"
        )
        _require(
            0.0 < self.max_wheel_speed_mps <= 0.7,
            f"{key}.max_wheel_speed_mps",
            "must be in (0, 0.7]",
        )
        _require(0.1 < self.wheel_base_m < 1.0, f"{key}.wheel_base_m", "must be in (0.1, 1.0) m")
        _require(
            0.0 < self.max_start_delay_s <= 3600.0,
            f"{key}.max_start_delay_s",
            "must be in (0, 3600] s",
        )


@dataclass(frozen=True)
class StartGateSection:
    """[start_gate]: where a run may start.

    kind "ellipse": the thesis's region (semi-axes default to 3r/2 and r) and a heading
    limit; "region": the start region ``qbotd basin`` measured (``region``, a file relative
    to the config's directory, loaded when the config is checked), judged by the criterion
    below (converged within ``max_settle_s``, reversing and at the wheel limit on at most
    the given fractions of the run's ticks) at the start's nearest grid point or at every
    corner of its cell (``region_lookup``); "none": no check.
    """

    kind: GateKind = "ellipse"
    center_x_m: float = 0.0
    center_y_m: float = 0.0
    semi_axis_x_m: float = 0.0
    semi_axis_y_m: float = 0.0
    max_heading_error_rad: float = math.pi
    x0_tolerance_m: float = 0.05
    x0_tolerance_rad: float = 0.2
    region: str = ""
    region_lookup: RegionLookup = "nearest"
    max_settle_s: float = 15.0
    max_reversing_fraction: float = 0.02
    max_saturated_fraction: float = 0.1

    def region_path(self) -> Path:
        """The region file (made absolute from the config file's directory when parsed)."""
        return Path(self.region).expanduser()

    def check(self, key: str) -> None:
        """Validate the values (kind "region": the file is read and checked here)."""
        require_word(self.kind, f"{key}.kind", words.GateKind)
        _require(
            self.semi_axis_x_m >= 0.0 and self.semi_axis_y_m >= 0.0,
            f"{key}.semi_axis_*",
            "must be >= 0 (0: from the table)",
        )
        _require(
            0.0 < self.max_heading_error_rad <= math.pi,
            f"{key}.max_heading_error_rad",
            "must be in (0, pi]",
        )
        _require(
            self.x0_tolerance_m > 0.0 and self.x0_tolerance_rad > 0.0,
            f"{key}.x0_tolerance_*",
            "must be > 0",
        )
        require_word(self.region_lookup, f"{key}.region_lookup", words.RegionLookup)
        _require(self.max_settle_s > 0.0, f"{key}.max_settle_s", "must be > 0 s")
        for name in ("max_reversing_fraction", "max_saturated_fraction"):
            _require(0.0 <= getattr(self, name) <= 1.0, f"{key}.{name}", "must be in [0, 1]")
        if self.kind == "region":
            _require(
                self.region != "",
                f"{key}.region",
                "kind = 'region' needs the file `qbotd basin --out PREFIX` wrote (PREFIX.npz)",
            )
            from qbotd.control.start_region import RegionError, load_region  # numpy, only when used

            try:
                load_region(self.region_path())
            except RegionError as exc:
                raise ConfigError(f"{key}.region: {exc}") from None


@dataclass(frozen=True)
class SafetySection:
    """[safety]: what stops the robot."""

    mocap_timeout_s: float = 0.5
    pose_fresh_s: float = 0.05
    feedback_timeout_s: float = 0.1
    geofence_m: tuple[float, float, float, float] = (-2.5, 2.5, -2.5, 2.5)
    stop_on_bumper: bool = True
    stop_on_cliff: bool = True
    stop_on_wheel_drop: bool = True
    stop_on_overcurrent: bool = True
    # another robot (its qbot/<id>/state) closer than this, centre to centre, stops a run
    # and refuses a start; 0 disables (no subscription). Its state older than the timeout
    # is forgotten (an event says so once).
    separation_m: float = 0.4
    neighbour_timeout_s: float = 0.5

    def check(self, key: str) -> None:
        """Validate the values."""
        _require(self.mocap_timeout_s >= 0.0, f"{key}.mocap_timeout_s", "must be >= 0")
        _require(0.0 < self.pose_fresh_s <= 1.0, f"{key}.pose_fresh_s", "must be in (0, 1]")
        _require(
            0.0 < self.feedback_timeout_s <= 5.0, f"{key}.feedback_timeout_s", "must be in (0, 5]"
        )
        x0, x1, y0, y1 = self.geofence_m
        _require(
            x0 < x1 and y0 < y1,
            f"{key}.geofence_m",
            "must be [x_min, x_max, y_min, y_max] with min < max",
        )
        _require(
            0.0 <= self.separation_m <= 10.0, f"{key}.separation_m", "must be in [0, 10] m (0: off)"
        )
        _require(
            0.0 < self.neighbour_timeout_s <= 10.0,
            f"{key}.neighbour_timeout_s",
            "must be in (0, 10] s",
        )
