"""Daemon configuration: one TOML file loaded into frozen dataclasses and validated.

    from qbotd.config import Config, ConfigError, load_config, parse_config

The loader (``qbotd.config.loader``) assembles the sections defined beside it.
"""

from qbotd.config.loader import (
    Config,
    ConfigError,
    ControlSection,
    CorrectionEntry,
    DaemonSection,
    DriversSection,
    FilterSection,
    GainsSection,
    KobukiSection,
    NatNetSection,
    OnlineCalibrationSection,
    PlantSection,
    RecordingSection,
    RunSection,
    SafetySection,
    StartGateSection,
    TelemetrySection,
    load_config,
    parse_config,
)

__all__ = [
    "Config",
    "ConfigError",
    "ControlSection",
    "CorrectionEntry",
    "DaemonSection",
    "DriversSection",
    "FilterSection",
    "GainsSection",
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
