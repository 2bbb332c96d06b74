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
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from drivers.builtin import BUILTIN_DRIVERS
from drivers.driver_url import DriverUrl
from drivers.options import DriverOptionError, option_table
from drivers.registry import DriverSpec, check_drivers, default_registry
from qbotd.config.control import DaemonSection, RunSection, SafetySection, StartGateSection
from qbotd.config.corrections import CorrectionEntry, OnlineCalibrationSection
from qbotd.config.drivers import DriversSection, KobukiSection, NatNetSection, PlantSection
from qbotd.config.errors import ConfigError
from qbotd.config.errors import require as _require
from qbotd.config.estimation import ControlSection
from qbotd.config.filter import FilterSection
from qbotd.config.gains import GainsSection
from qbotd.config.legacy import OLD_KEYS, map_old_keys, old_driver_url
from qbotd.config.outputs import RecordingSection, TelemetrySection

__all__ = [
    "Config",
    "ConfigError",
    "ControlSection",
    "CorrectionEntry",
    "DaemonSection",
    "DriversSection",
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
    """A whole deployment: which drivers, and every section.

    driver_sections: the tables of sections named by an outside driver (its options).
    """

    drivers: DriversSection = field(default_factory=DriversSection)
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
    driver_sections: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    base_dir: str = "."

    @property
    def drive_sink(self) -> str:
        """The base's scheme (``plant``, ``kobuki``, ...): what the old key named."""
        return self.drivers.base.scheme

    @property
    def pose_source(self) -> str:
        """The pose source's scheme (``plant``, ``natnet``, ``odometry``, ...)."""
        return self.drivers.pose.scheme

    def driver_options(self, spec: DriverSpec) -> Mapping[str, Any]:
        """The table of a driver's options: its section (built-in or outside), or empty."""
        if not spec.section:
            return {}
        typed = getattr(self, spec.section, None) if spec.section in _OPTION_SECTIONS else None
        if typed is not None:
            return option_table(typed)
        return self.driver_sections.get(spec.section, {})

    def check(self) -> None:
        """Validate every section and the drivers (known schemes that go together)."""
        try:
            for f in dataclasses.fields(self):
                value = getattr(self, f.name)
                if dataclasses.is_dataclass(value):
                    value.check(f.name)  # type: ignore[union-attr]
            check_drivers(self.drivers.base, self.drivers.pose, self.driver_options)
        except DriverOptionError as exc:
            raise ConfigError(str(exc)) from None
        for i, entry in enumerate(self.corrections):
            entry.check(f"corrections[{i}]")

    def resolve(self, path: str) -> Path:
        """A path from the config, relative to the config file's directory."""
        p = Path(path).expanduser()
        return p if p.is_absolute() else Path(self.base_dir) / p

    def replace(self, **changes: Any) -> Config:
        """A copy with whole fields or ``section__key`` values changed, validated again."""
        for old, key in OLD_KEYS.items():  # the old driver names, as in a file
            if old in changes:
                url = DriverUrl.parse(old_driver_url(old, changes.pop(old)), f"drivers.{key}")
                changes[f"drivers__{key}"] = url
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


_NOT_KEYS = frozenset({"base_dir", "driver_sections"})
# the sections that hold a built-in driver's options (typed); other drivers' are tables
_OPTION_SECTIONS = frozenset(spec.section for spec in BUILTIN_DRIVERS)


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
    if hint is DriverUrl:
        _require(isinstance(value, str), key, f"must be a driver URL (str), got {value!r}")
        try:
            return DriverUrl.parse(value, key)
        except DriverOptionError as exc:
            raise ConfigError(str(exc)) from None
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return _build(key, hint, value)
    raise ConfigError(f"{key}: unsupported type {hint}")  # pragma: no cover - a coding error


def _build(prefix: str, cls: Any, data: Any) -> Any:
    _require(isinstance(data, dict), prefix or "config", f"must be a table, got {data!r}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls) if f.name not in _NOT_KEYS}
    for key in data:
        if key not in names:
            where = f"{prefix}.{key}" if prefix else key
            raise ConfigError(f"{where}: unknown key (known: {', '.join(sorted(names))})")
    kwargs = {k: _coerce(f"{prefix}.{k}" if prefix else k, hints[k], v) for k, v in data.items()}
    return cls(**kwargs)


def _outside_sections(data: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(data without them, the sections named by an outside driver's spec)."""
    known = {f.name for f in dataclasses.fields(Config)}
    registry = default_registry()
    sections = {registry.spec(s).section for s in registry.schemes()} - known - {""}
    outside = {k: v for k, v in data.items() if k in sections}
    for key, value in outside.items():
        _require(isinstance(value, dict), key, f"must be a table, got {value!r}")
    return {k: v for k, v in data.items() if k not in outside}, outside


def parse_config(data: dict[str, Any], *, base_dir: Path | str = ".") -> Config:
    """Build and validate a Config from already-parsed TOML data (old driver keys mapped)."""
    data, outside = _outside_sections(map_old_keys(data))
    config: Config = _build("", Config, data)
    config = dataclasses.replace(config, base_dir=str(base_dir), driver_sections=outside)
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
