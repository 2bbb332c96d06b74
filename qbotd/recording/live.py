"""The live view: a Rerun gRPC server inside the daemon that viewers connect to.

One server lives as long as the recordings manager (the daemon), so its address stays the
same from run to run: ``rerun rerun+http://127.0.0.1:PORT/proxy`` opens a viewer that shows
every run as it happens, each run a recording of its own with the file's layout. Each run's
:class:`qbotd.recording.Recorder` sends to it as a second sink beside its file (a gRPC
client of this in-process server, on loopback), in the batches it writes to the file.

The server is Rerun's message proxy (``rr.GrpcServerSink``) hosted by a stream of its own
that logs nothing. It keeps what it received for viewers that connect late, up to
``buffer_mb``: past that it drops the oldest (Rerun keeps static data, the reference path and
the layout, whatever the limit), so a daemon that nobody watches holds at most that much. A
viewer that disconnects, or never connects, changes nothing for the file or the loop.

Rerun reports neither a port it cannot bind nor the port it chose for 0 (its uri then says
0); so the address is probed here first: a port taken is a one-line error naming the key,
and port 0 becomes a free port found by binding one (a small race with other programs
binding at the same moment, the same as any "pick a free port").
"""

from __future__ import annotations

import ipaddress
import logging
import socket
from typing import Final

import rerun as rr

from qbotd.recording.errors import RecordingError
from qbotd.recording.sinks import disconnect

__all__ = ["BUFFER_MB_RANGE", "LiveServer", "view_command"]

logger = logging.getLogger(__name__)

BUFFER_MB_RANGE: Final = (1, 4096)
_APP_ID: Final = "qbotd-live-server"  # the hosting stream's; it logs nothing


def view_command(url: str) -> str:
    """The command that opens a viewer on ``url``."""
    return f"rerun {url}"


def _free_port(host: str, port: int, key: str) -> int:
    """``port`` if it can be bound on ``host`` (else RecordingError), or a free one for 0."""
    family = socket.AF_INET6 if ipaddress.ip_address(host).version == 6 else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server binds
        try:
            probe.bind((host, port))
        except OSError as exc:
            raise RecordingError(
                f"{key}: cannot serve the live view on {host}:{port}: {exc.strerror or exc}"
            ) from None
        return int(probe.getsockname()[1])


class LiveServer:
    """A Rerun gRPC server on ``host``:``port`` (0: a free port) keeping at most
    ``buffer_mb`` MiB for late viewers. ``url`` is what a viewer connects to. The recordings
    manager owns it: it opens it before the first recorder and closes it after the last."""

    def __init__(
        self, host: str = "127.0.0.1", port: int = 0, *, buffer_mb: int = 64,
        key: str = "recording.view",
    ) -> None:  # fmt: skip
        low, high = BUFFER_MB_RANGE
        if not low <= buffer_mb <= high:
            raise RecordingError(f"{key}_buffer_mb must be in [{low}, {high}]")
        try:
            ipaddress.ip_address(host)
        except ValueError:
            raise RecordingError(f"{key}_host must be an IP address, not {host!r}") from None
        self.port = _free_port(host, port, f"{key}_port")
        self.host = host
        self.buffer_mb = buffer_mb
        self._stream: rr.RecordingStream | None = rr.RecordingStream(
            _APP_ID, send_properties=False
        )
        sink = rr.GrpcServerSink(host, self.port, server_memory_limit=f"{buffer_mb}MiB")
        self.url: str = sink.uri
        try:
            self._stream.set_sinks(sink)
            self._stream.flush(timeout_sec=2.0)  # raises if the server thread could not bind
        except (RuntimeError, OSError, ValueError) as exc:
            self.close()
            raise RecordingError(f"{key}: cannot serve the live view on {self.url}: {exc}") from exc
        logger.info(
            "live view: serving on %s (keeps the last %d MiB); watch with: %s",
            self.url, buffer_mb, view_command(self.url),
        )  # fmt: skip

    def close(self) -> None:
        """Shut the server down (viewers see the stream end). Idempotent."""
        stream, self._stream = self._stream, None
        if stream is not None:
            disconnect(stream)

    def __enter__(self) -> LiveServer:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()
