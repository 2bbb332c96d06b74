"""Daemon configuration: one TOML file loaded into frozen dataclasses and validated.

Every section and key is optional except where the chosen drivers need it; unknown keys
are rejected with their full name (``safety.mocap_timout_s``), wrong types and values with
the key and the reason. ``deploy/*.toml`` are commented examples of every field.

    ConfigError (ValueError): anything wrong with a configuration file or value.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
import typing
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from drivers.natnet.addresses import (
    NatNetAddressError,
    check_host,
    check_ipv4,
    check_local_address,
    check_multicast_group,
    resolve_ipv4,
)

__all__ = [
    "Config",
    "ConfigError",
    "DaemonSection",
    "KobukiSection",
    "NatNetSection",
    "PlantSection",
    "RecordingSection",
    "RunSection",
    "SafetySection",
    "StartGateSection",
    "TelemetrySection",
    "load_config",
    "parse_config",
]


class ConfigError(ValueError):
    """A configuration file or value is invalid; the message names the key."""


def _require(ok: bool, key: str, why: str) -> None:
    if not ok:
        raise ConfigError(f"{key}: {why}")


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
            0 <= self.realtime_priority <= 99, f"{key}.realtime_priority", "must be 0 (off) to 99"
        )
        _require(self.overrun_streak >= 1, f"{key}.overrun_streak", "must be >= 1")


@dataclass(frozen=True)
class RunSection:
    """[run]: the gain table, input corrections and when trajectory time starts."""

    table: str = "builtin:circle_r0.5_T9"
    v_correction: float = 1.0
    omega_correction: float = 1.0
    start_on: str = "motion"
    motion_threshold_m: float = 0.002
    motion_timeout_s: float = 5.0
    autostart: bool = False
    max_duration_s: float = 0.0
    max_wheel_speed_mps: float = 0.7
    wheel_base_m: float = 0.235
    path_floor_m: float = 0.1  # the summary's odometer counts steps of at least this (noise)

    def check(self, key: str) -> None:
        """Validate the values."""
        _require(0.0 < self.path_floor_m <= 1.0, f"{key}.path_floor_m", "must be in (0, 1] m")
        _require(0.0 < self.v_correction <= 2.0, f"{key}.v_correction", "must be in (0, 2]")
        _require(0.0 < self.omega_correction <= 2.0, f"{key}.omega_correction", "must be in (0, 2]")
        _require(
            self.start_on in ("motion", "command"),
            f"{key}.start_on",
            "must be 'motion' or 'command'",
        )
        _require(self.motion_threshold_m > 0.0, f"{key}.motion_threshold_m", "must be > 0")
        _require(self.motion_timeout_s > 0.0, f"{key}.motion_timeout_s", "must be > 0")
        _require(
            self.max_duration_s >= 0.0, f"{key}.max_duration_s", "must be >= 0 (0: whole table)"
        )
        _require(
            0.0 < self.max_wheel_speed_mps <= 0.7,
            f"{key}.max_wheel_speed_mps",
            "must be in (0, 0.7]",
        )
        _require(0.1 < self.wheel_base_m < 1.0, f"{key}.wheel_base_m", "must be in (0.1, 1.0) m")


@dataclass(frozen=True)
class StartGateSection:
    """[start_gate]: where a run may start; semi-axes default to the thesis's 3r/2 and r."""

    kind: str = "ellipse"
    center_x_m: float = 0.0
    center_y_m: float = 0.0
    semi_axis_x_m: float = 0.0
    semi_axis_y_m: float = 0.0
    max_heading_error_rad: float = math.pi
    x0_tolerance_m: float = 0.05
    x0_tolerance_rad: float = 0.2

    def check(self, key: str) -> None:
        """Validate the values."""
        _require(self.kind in ("ellipse", "none"), f"{key}.kind", "must be 'ellipse' or 'none'")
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


@dataclass(frozen=True)
class NatNetSection:
    """[natnet]: the Motive server and the rigid body.

    ``check`` validates the values' form at load time; ``check_host`` what depends on this
    machine (the server's name resolves, the local interface is one of its addresses),
    called before the NatNet client starts, so that ``qbotd stop-base`` and checking a
    lab's config elsewhere never depend on the network.
    """

    server: str = "127.0.0.1"
    command_port: int = 1510
    data_port: int = 1511
    multicast_group: str = ""
    local_interface: str = "127.0.0.1"
    rigid_body_id: int = 1
    up_axis: str = "y"
    yaw_offset_rad: float = 0.0
    fixed_latency_s: float = 0.01
    connect_timeout_s: float = 3.0
    resync_frames: int = 3
    first_pose_timeout_s: float = 20.0
    diagnosis_log_period_s: float = 30.0

    def check(self, key: str) -> None:
        """Validate the values."""
        _require(0 < self.command_port < 65536, f"{key}.command_port", "must be a UDP port 1-65535")
        _require(
            0 <= self.data_port < 65536, f"{key}.data_port", "must be a UDP port (0: any free)"
        )
        _address(check_host, self.server, f"{key}.server")
        _address(check_ipv4, self.local_interface, f"{key}.local_interface")
        if self.multicast_group:
            _address(check_multicast_group, self.multicast_group, f"{key}.multicast_group")
        _require(self.up_axis in ("y", "z"), f"{key}.up_axis", "must be 'y' or 'z'")
        _require(self.fixed_latency_s >= 0.0, f"{key}.fixed_latency_s", "must be >= 0")
        _require(self.connect_timeout_s > 0.0, f"{key}.connect_timeout_s", "must be > 0")
        _require(
            2 <= self.resync_frames <= 1000,
            f"{key}.resync_frames",
            "must be in [2, 1000] (late frames in a row before the numbering is adopted)",
        )
        _require(
            self.first_pose_timeout_s >= 0.0,
            f"{key}.first_pose_timeout_s",
            "must be >= 0 (0: wait for the rigid body forever)",
        )
        _require(
            self.diagnosis_log_period_s >= 0.0,
            f"{key}.diagnosis_log_period_s",
            "must be >= 0 (0: never log the diagnosis)",
        )

    def check_host(self, key: str) -> None:
        """Validate what depends on this machine: the server resolves, the interface exists."""
        _address(resolve_ipv4, self.server, f"{key}.server")
        _address(check_local_address, self.local_interface, f"{key}.local_interface")


def _address(check: Callable[[str], object], value: str, key: str) -> None:
    try:
        check(value)
    except NatNetAddressError as exc:
        raise ConfigError(f"{key}: {exc}") from None


@dataclass(frozen=True)
class KobukiSection:
    """[kobuki]: the serial link."""

    port: str = "/dev/kobuki"
    watchdog_s: float = 0.5
    connect_timeout_s: float = 3.0
    use_gyro_heading: bool = True
    odometry_start_pose: tuple[float, float, float] = (0.4, 0.0, math.pi / 2)

    def check(self, key: str) -> None:
        """Validate the values."""
        _require(bool(self.port), f"{key}.port", "must name a device or URL")
        _require(0.0 < self.watchdog_s <= 0.5, f"{key}.watchdog_s", "must be in (0, 0.5]")
        _require(self.connect_timeout_s > 0.0, f"{key}.connect_timeout_s", "must be > 0")


@dataclass(frozen=True)
class PlantSection:
    """[plant]: the in-process simulated robot (pose = plant, drive = plant)."""

    start_pose: tuple[float, float, float] = (0.4, 0.0, math.pi / 2)
    forward_speed_scale: float = 1.0
    actuation_latency_s: float = 0.0
    start_delay_s: float = 0.0
    pose_noise_m: float = 0.0
    seed: int = 0

    def check(self, key: str) -> None:
        """Validate the values."""
        _require(
            0.0 < self.forward_speed_scale <= 2.0, f"{key}.forward_speed_scale", "must be in (0, 2]"
        )
        _require(
            self.actuation_latency_s >= 0.0 and self.start_delay_s >= 0.0,
            f"{key}.*_s",
            "must be >= 0",
        )
        _require(self.pose_noise_m >= 0.0, f"{key}.pose_noise_m", "must be >= 0")
        _require(self.seed >= 0, f"{key}.seed", f"must be >= 0 (a numpy seed), got {self.seed}")


@dataclass(frozen=True)
class TelemetrySection:
    """[telemetry]: zenoh; the default listens on loopback only.

    listen/connect: empty (the default) means the zenoh_config file's endpoints, or without
    a file the built-in ones (listen on tcp/127.0.0.1:7447, connect nowhere); a non-empty
    list overrides the file's (deploy/zenoh/README.md, "Precedence").
    """

    enabled: bool = True
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    zenoh_config: str = ""
    command_timeout_s: float = 1.0
    command_queue: int = 16
    stop_holdoff_s: float = 2.0
    id_check_s: float = 0.5

    def check(self, key: str) -> None:
        """Validate the values."""
        from qbotd.telemetry.endpoints import check_endpoint
        from qbotd.telemetry.errors import TelemetryConfigError

        for name, endpoints in (("listen", self.listen), ("connect", self.connect)):
            for endpoint in endpoints:
                try:
                    check_endpoint(endpoint, f"{key}.{name}", listen=name == "listen")
                except TelemetryConfigError as exc:
                    raise ConfigError(str(exc)) from None
        _require(
            0.0 < self.command_timeout_s <= 30.0, f"{key}.command_timeout_s", "must be in (0, 30]"
        )
        _require(1 <= self.command_queue <= 1024, f"{key}.command_queue", "must be in [1, 1024]")
        _require(0.0 <= self.stop_holdoff_s <= 60.0, f"{key}.stop_holdoff_s", "must be in [0, 60]")
        _require(0.0 < self.id_check_s <= 10.0, f"{key}.id_check_s", "must be in (0, 10]")


@dataclass(frozen=True)
class RecordingSection:
    """[recording]: one Rerun .rrd per run."""

    enabled: bool = True
    directory: str = "runs"
    connect_viewer: str = ""

    def check(self, key: str) -> None:
        """Validate the values."""
        _require(bool(self.directory), f"{key}.directory", "must not be empty")


@dataclass(frozen=True)
class Config:
    """A whole deployment: which drivers, and every section."""

    pose_source: str = "plant"
    drive_sink: str = "plant"
    daemon: DaemonSection = field(default_factory=DaemonSection)
    run: RunSection = field(default_factory=RunSection)
    start_gate: StartGateSection = field(default_factory=StartGateSection)
    safety: SafetySection = field(default_factory=SafetySection)
    natnet: NatNetSection = field(default_factory=NatNetSection)
    kobuki: KobukiSection = field(default_factory=KobukiSection)
    plant: PlantSection = field(default_factory=PlantSection)
    telemetry: TelemetrySection = field(default_factory=TelemetrySection)
    recording: RecordingSection = field(default_factory=RecordingSection)
    base_dir: str = "."

    def check(self) -> None:
        """Validate the driver choice and every section."""
        _require(
            self.pose_source in ("natnet", "odometry", "plant"),
            "pose_source",
            "must be natnet, odometry or plant",
        )
        _require(self.drive_sink in ("kobuki", "plant"), "drive_sink", "must be kobuki or plant")
        _require(
            (self.pose_source == "plant") == (self.drive_sink == "plant"),
            "pose_source",
            "the plant is both pose source and drive sink, or neither",
        )
        _require(
            self.pose_source != "odometry" or self.drive_sink == "kobuki",
            "pose_source",
            "odometry needs drive_sink = kobuki",
        )
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if dataclasses.is_dataclass(value):
                value.check(f.name)  # type: ignore[union-attr]

    def resolve(self, path: str) -> Path:
        """A path from the config, relative to the config file's directory."""
        p = Path(path).expanduser()
        return p if p.is_absolute() else Path(self.base_dir) / p

    def replace(self, **changes: Any) -> Config:
        """A copy with whole fields or ``section__key`` values changed, validated again."""
        direct = {k: v for k, v in changes.items() if "__" not in k}
        for key, value in changes.items():
            if "__" in key:
                section, name = key.split("__", 1)
                direct[section] = dataclasses.replace(
                    direct.get(section, getattr(self, section)), **{name: value}
                )
        new = dataclasses.replace(self, **direct)
        new.check()
        return new


def _coerce(key: str, hint: Any, value: Any) -> Any:
    origin = typing.get_origin(hint)
    if hint is float:
        _require(
            isinstance(value, int | float) and not isinstance(value, bool),
            key,
            f"must be a number, got {value!r}",
        )
        _require(math.isfinite(value), key, f"must be finite, got {value!r}")
        return float(value)
    if hint is bool or hint is int or hint is str:
        ok = isinstance(value, hint) and (hint is bool or not isinstance(value, bool))
        _require(ok, key, f"must be {hint.__name__}, got {value!r}")
        return value
    if origin is tuple:
        args = typing.get_args(hint)
        _require(isinstance(value, list), key, f"must be a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(f"{key}[{i}]", args[0], v) for i, v in enumerate(value))
        _require(len(value) == len(args), key, f"must have {len(args)} items, got {len(value)}")
        return tuple(
            _coerce(f"{key}[{i}]", a, v) for i, (a, v) in enumerate(zip(args, value, strict=True))
        )
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return _build(key, hint, value)
    raise ConfigError(f"{key}: unsupported type {hint}")  # pragma: no cover - a coding error


def _build(prefix: str, cls: Any, data: Any) -> Any:
    _require(isinstance(data, dict), prefix or "config", f"must be a table, got {data!r}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls) if f.name != "base_dir"}
    for key in data:
        if key not in names:
            where = f"{prefix}.{key}" if prefix else key
            raise ConfigError(f"{where}: unknown key (known: {', '.join(sorted(names))})")
    kwargs = {k: _coerce(f"{prefix}.{k}" if prefix else k, hints[k], v) for k, v in data.items()}
    return cls(**kwargs)


def parse_config(data: dict[str, Any], *, base_dir: Path | str = ".") -> Config:
    """Build and validate a Config from already-parsed TOML data."""
    config: Config = _build("", Config, data)
    config = dataclasses.replace(config, base_dir=str(base_dir))
    config.check()
    return config


def load_config(path: Path | str) -> Config:
    """Read, parse and validate a TOML configuration file."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such configuration file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from exc
    try:
        return parse_config(data, base_dir=path.resolve().parent)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc
