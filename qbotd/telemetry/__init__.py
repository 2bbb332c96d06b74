"""Zenoh telemetry and commands of qbotd: state/event publishing, status, commands, a client."""

from __future__ import annotations

from qbotd.telemetry.client import QbotClient, to_json
from qbotd.telemetry.commands import (
    Command,
    CommandHandler,
    CommandReply,
    LoadCommand,
    StartCommand,
    StopCommand,
    Verb,
    parse_command,
)
from qbotd.telemetry.config import DEFAULT_ENDPOINT, ZenohSettings, make_zenoh_config
from qbotd.telemetry.errors import (
    CommandError,
    NoReplyError,
    TelemetryConfigError,
    TelemetryError,
)
from qbotd.telemetry.keys import DEFAULT_ROBOT_ID, RobotKeys
from qbotd.telemetry.publisher import Telemetry, TelemetryCounters
from qbotd.telemetry.schema import StateSample, Status, decode_state

__all__ = [
    "DEFAULT_ENDPOINT",
    "DEFAULT_ROBOT_ID",
    "Command",
    "CommandError",
    "CommandHandler",
    "CommandReply",
    "LoadCommand",
    "NoReplyError",
    "QbotClient",
    "RobotKeys",
    "StartCommand",
    "StateSample",
    "Status",
    "StopCommand",
    "Telemetry",
    "TelemetryConfigError",
    "TelemetryCounters",
    "TelemetryError",
    "Verb",
    "ZenohSettings",
    "decode_state",
    "make_zenoh_config",
    "parse_command",
    "to_json",
]
