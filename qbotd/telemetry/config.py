"""Zenoh session configuration: the embedded loopback-only default, endpoints, config files."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import zenoh

from qbotd.telemetry.endpoints import check_endpoint
from qbotd.telemetry.errors import TelemetryConfigError

__all__ = ["DEFAULT_ENDPOINT", "ZenohSettings", "make_zenoh_config"]

DEFAULT_ENDPOINT: Final = "tcp/127.0.0.1:7447"
_SYNTAX_AT: Final = re.compile(r"-->\s*(\d+):(\d+)")
_SOURCE: Final = re.compile(r"\s+at /\S+\.rs:\d+\.?")


def _check_endpoints(endpoints: tuple[str, ...], what: str) -> None:
    for endpoint in endpoints:
        check_endpoint(endpoint, f"{what} endpoint", listen=what == "listen")


@dataclass(frozen=True, slots=True)
class ZenohSettings:
    """How to open a zenoh session.

    listen/connect: endpoints such as ``tcp/127.0.0.1:7447``; None keeps the config file's
    value, or, without a file, the embedded default (a daemon listens on DEFAULT_ENDPOINT and
    connects nowhere; a client listens nowhere and connects to DEFAULT_ENDPOINT).
    config_path: a zenoh json5 config file (e.g. deploy/zenoh/lab-daemon.json5) used as the
    base instead of the embedded default; credentials and access control live there.
    """

    listen: tuple[str, ...] | None = None
    connect: tuple[str, ...] | None = None
    config_path: Path | None = None

    def __post_init__(self) -> None:
        _check_endpoints(self.listen or (), "listen")
        _check_endpoints(self.connect or (), "connect")


def _embedded(*, client: bool) -> dict[str, object]:
    # Peer mode, loopback only, no multicast or gossip discovery: nothing leaves the host
    # unless a config file or explicit endpoints say so.
    return {
        "mode": "peer",
        "listen": {"endpoints": [] if client else [DEFAULT_ENDPOINT]},
        "connect": {"endpoints": [DEFAULT_ENDPOINT] if client else []},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
    }


def _file_error(path: Path, exc: zenoh.ZError) -> str:
    """One line: a json5 syntax error with its line and column, or zenoh's objection."""
    text = str(exc)
    where = _SYNTAX_AT.search(text)
    if where is not None:
        expected = text.rsplit("= ", 1)[-1].split(" at /")[0].strip()
        line, column = where.groups()
        return f"zenoh config file {path}: json5 syntax error at {line}:{column}: {expected}"
    detail = " ".join(_SOURCE.sub("", text).split())[:300]
    return f"zenoh config file {path} is not a valid zenoh configuration: {detail}"


def make_zenoh_config(settings: ZenohSettings, *, client: bool = False) -> zenoh.Config:
    """Build the zenoh Config for a daemon (client=False) or a client session."""
    if settings.config_path is not None:
        path = settings.config_path
        if not path.is_file():
            raise TelemetryConfigError(f"zenoh config file {path} does not exist")
        try:
            config = zenoh.Config.from_file(str(path))
        except zenoh.ZError as exc:
            raise TelemetryConfigError(_file_error(path, exc)) from None
    else:
        config = zenoh.Config.from_json5(json.dumps(_embedded(client=client)))
    try:
        if settings.listen is not None:
            config.insert_json5("listen/endpoints", json.dumps(list(settings.listen)))
        if settings.connect is not None:
            config.insert_json5("connect/endpoints", json.dumps(list(settings.connect)))
    except zenoh.ZError as exc:
        raise TelemetryConfigError(f"zenoh rejected the endpoints: {exc}") from None
    return config
