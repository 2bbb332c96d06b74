"""Config sections of the outputs: [telemetry] (zenoh), [recording] (rerun)."""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass
from typing import TYPE_CHECKING

from qbotd.config import words
from qbotd.config.errors import ConfigError
from qbotd.config.errors import require as _require
from qbotd.config.words import require_word

if TYPE_CHECKING:
    from qbotd.config.words import StatePublish
else:  # the loader coerces by runtime type (qbotd.config.words)
    StatePublish = str

__all__ = ["RecordingSection", "TelemetrySection"]


@dataclass(frozen=True)
class TelemetrySection:
    """[telemetry]: zenoh; the default listens on loopback only.

    listen/connect: empty (the default) means the zenoh_config file's endpoints, or without
    a file the built-in ones (listen on tcp/127.0.0.1:7447, connect nowhere); a non-empty
    list overrides the file's (deploy/zenoh/README.md, "Precedence").
    command_rate_hz/command_burst: the token bucket every command but ``stop`` passes (the
    excess is refused "rate limited"); state_publish: "loop" (the default) puts each tick
    on the loop thread, "thread" hands it to a telemetry thread (qbotd.telemetry.statepub).
    """

    enabled: bool = True
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    zenoh_config: str = ""
    command_timeout_s: float = 1.0
    command_queue: int = 16
    stop_holdoff_s: float = 2.0
    id_check_s: float = 0.5
    command_rate_hz: float = 20.0
    command_burst: int = 10
    state_publish: StatePublish = "loop"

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
        _require(
            0.0 < self.command_rate_hz <= 1000.0, f"{key}.command_rate_hz", "must be in (0, 1000]"
        )
        _require(1 <= self.command_burst <= 1000, f"{key}.command_burst", "must be in [1, 1000]")
        require_word(self.state_publish, f"{key}.state_publish", words.StatePublish)


@dataclass(frozen=True)
class RecordingSection:
    """[recording]: one Rerun .rrd per run.

    flush_period_s: the per-tick series reach the file once per period, as one batch of
    columns, so a killed daemon loses at most the last period (plus a few ms of writing).
    buffer_records: ticks and events waiting for the next batch; when a stalled writer lets
    it fill, the oldest are dropped and counted (status ``recording.dropped``); it must hold
    several periods of ticks (the default, 16384, is 32 periods at 100 Hz and 0.5 s).
    compact: rewrite each completed recording with one chunk per entity (rerun rrd optimize,
    in a child process when the run ends), which more than halves the file.
    view: also serve every run live to Rerun viewers (qbotd.recording.live) on
    view_host:view_port (loopback by default; port 0: a free port, logged at start), keeping
    at most view_buffer_mb MiB for viewers that connect late (the oldest dropped past it).
    """

    enabled: bool = True
    directory: str = "runs"
    connect_viewer: str = ""
    flush_period_s: float = 0.5
    buffer_records: int = 16384
    compact: bool = True
    view: bool = False
    view_host: str = "127.0.0.1"
    view_port: int = 9877
    view_buffer_mb: int = 64

    def check(self, key: str) -> None:
        """Validate the values."""
        _require(bool(self.directory), f"{key}.directory", "must not be empty")
        _require(
            0.05 <= self.flush_period_s <= 5.0, f"{key}.flush_period_s", "must be in [0.05, 5]"
        )
        _require(
            256 <= self.buffer_records <= 1_048_576,
            f"{key}.buffer_records",
            "must be in [256, 1048576]",
        )
        _require(0 <= self.view_port <= 65535, f"{key}.view_port", "must be in [0, 65535]")
        _require(1 <= self.view_buffer_mb <= 4096, f"{key}.view_buffer_mb", "must be in [1, 4096]")
        try:
            ipaddress.ip_address(self.view_host)
        except ValueError:
            raise ConfigError(f"{key}.view_host: must be an IP address") from None
