"""Daemon configuration: one TOML file loaded into frozen dataclasses and validated.

Every section and key is optional except where the chosen drivers need it; unknown keys
are rejected with their full name (``safety.mocap_timout_s``), wrong types and values with
the key and the reason. ``deploy/*.toml`` are commented examples of every field.

    ConfigError (ValueError): anything wrong with a configuration file or value.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from qbotd.config.control import DaemonSection, RunSection, SafetySection, StartGateSection
from qbotd.config.corrections import CorrectionEntry, OnlineCalibrationSection
from qbotd.config.drivers import KobukiSection, NatNetSection, PlantSection
from qbotd.config.errors import ConfigError
from qbotd.config.errors import require as _require
from qbotd.config.estimation import ControlSection
from qbotd.config.filter import FilterSection
from qbotd.config.gains import GainsSection
from qbotd.config.outputs import RecordingSection, TelemetrySection

__all__ = [
    "Config",
    "ConfigError",
    "ControlSection",
    "CorrectionEntry",
    "DaemonSection",
    "GainsSection",
    "FilterSection",
    "KobukiSection",
    "NatNetSection",
    "OnlineCalibrationSection",
    "PlantSection",
    "RecordingSection",
    "RunSection",
    "SafetySection",
    "StartGateSection",
    "TelemetrySection",
    "load_config",
    "parse_config",
]


@dataclass(frozen=True)
class Config:
    """A whole deployment: which drivers, and every section."""

    pose_source: str = "plant"
    drive_sink: str = "plant"
    daemon: DaemonSection = field(default_factory=DaemonSection)
    run: RunSection = field(default_factory=RunSection)
    start_gate: StartGateSection = field(default_factory=StartGateSection)
    safety: SafetySection = field(default_factory=SafetySection)
    control: ControlSection = field(default_factory=ControlSection)
    gains: GainsSection = field(default_factory=GainsSection)
    corrections: tuple[CorrectionEntry, ...] = ()  # per table; [run] is the fallback
    online_calibration: OnlineCalibrationSection = field(default_factory=OnlineCalibrationSection)
    filter: FilterSection = field(default_factory=FilterSection)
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
        for i, entry in enumerate(self.corrections):
            entry.check(f"corrections[{i}]")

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
    if config.start_gate.region:  # the measured start region, relative to the config file
        region = str(config.resolve(config.start_gate.region))
        gate = dataclasses.replace(config.start_gate, region=region)
        config = dataclasses.replace(config, start_gate=gate)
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
