"""NatNetClient: unicast or multicast NatNet receiver that keeps the newest sample per rigid body.

A single background thread owns both sockets: it (re)sends NAT_CONNECT until server info
arrives, sends keep-alives in unicast, fetches model definitions, drains every datagram
that is waiting (``drivers.natnet.receive_loop``) and keeps only the newest frame per rigid
body. Callers read snapshots
(``latest_body``, ``stats``, ``diagnose``) and are never blocked on the network.

Only the server's datagrams are used (``drivers.natnet.origin``): frames from the server's
address, replies from its command port; the rest are dropped and counted as ``foreign``.
Frame numbers are ordered by ``drivers.natnet.sequence`` (late frames dropped, a numbering
that moved adopted after a few frames). While something is wrong (no server, no frames,
the rigid body missing) the thread logs the diagnosis, rate-limited.
"""

from __future__ import annotations

import logging
import socket
import threading
import time
from collections.abc import Callable
from typing import Final

from drivers.errors import NotConnectedError
from drivers.natnet.addresses import resolve_ipv4
from drivers.natnet.diagnosis import FIRST_LOG_S, ClientSetup, diagnose
from drivers.natnet.frame import FrameOfData
from drivers.natnet.messages import ServerInfo, encode_packet
from drivers.natnet.models import ModelDefinitions
from drivers.natnet.origin import ServerOrigin
from drivers.natnet.protocol import (
    DEFAULT_COMMAND_PORT,
    DEFAULT_DATA_PORT,
    MessageId,
    NatNetVersion,
)
from drivers.natnet.receive_loop import POLL_S as POLL_S
from drivers.natnet.receive_loop import ReceiveLoop
from drivers.natnet.receiver import FrameCallback, Receiver
from drivers.natnet.samples import ClientStats, LatencySource, RigidBodySample, estimate_latency
from drivers.natnet.sequence import RESYNC_FRAMES, FrameSequence
from drivers.natnet.sockets import open_command_socket, open_data_socket
from drivers.natnet.upkeep import Upkeep
from drivers.threads import NamedThread

__all__ = ["NatNetClient"]

logger = logging.getLogger(__name__)

DIAGNOSIS_LOG_PERIOD_S: Final = 30.0


class NatNetClient:
    """A NatNet client for one Motive server.

    server_host: Motive's address. command_port: its command port (1510).
    data_port: the multicast data port (1511); in unicast also tried for the data socket.
    multicast_group: join this group (multicast mode); None means unicast.
    local_interface: address of this host's network card facing Motive (sockets bind and
    the multicast group is joined on it).
    fixed_latency_s: latency assumed when frames carry no usable server timestamps (e.g.
    Flex 3 USB cameras, 2.x streams). network_latency_s: added to the server-side latency.
    keepalive_period_s: unicast keep-alive period (<= 1 s). connect_retry_s: NAT_CONNECT
    repeat period until server info arrives. version: force a bitstream version instead of
    the server info's. on_frame: called on the receive thread for every accepted frame,
    with its receive time; it must be quick and must not raise. resync_frames: late frames
    in a row after which the numbering is adopted again (``drivers.natnet.sequence``).
    rigid_body_id: the body the caller wants, named by the logged diagnosis.
    diagnosis_log_period_s: the receive thread logs the diagnosis (WARNING) while there is
    one, first ``FIRST_LOG_S`` after start, then every this many seconds (0: never).
    A ``server_host`` that does not resolve raises NatNetAddressError.
    """

    def __init__(
        self,
        server_host: str,
        *,
        command_port: int = DEFAULT_COMMAND_PORT,
        data_port: int = DEFAULT_DATA_PORT,
        multicast_group: str | None = None,
        local_interface: str = "127.0.0.1",
        fixed_latency_s: float = 0.010,
        network_latency_s: float = 0.0005,
        keepalive_period_s: float = 0.5,
        connect_retry_s: float = 1.0,
        version: NatNetVersion | None = None,
        on_frame: FrameCallback | None = None,
        resync_frames: int = RESYNC_FRAMES,
        rigid_body_id: int | None = None,
        diagnosis_log_period_s: float = DIAGNOSIS_LOG_PERIOD_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if fixed_latency_s < 0.0 or network_latency_s < 0.0:
            raise ValueError("latencies must be >= 0")
        if diagnosis_log_period_s < 0.0:
            raise ValueError(f"diagnosis_log_period_s must be >= 0, got {diagnosis_log_period_s}")
        self._setup = ClientSetup(
            server_host, command_port, data_port, multicast_group, local_interface
        )
        self._server = (resolve_ipv4(server_host), command_port)
        self._sequence = FrameSequence(resync_frames)
        self._rigid_body_id = rigid_body_id
        self._diagnosis_period_s = diagnosis_log_period_s
        self._next_diagnosis_s = 0.0
        self._fixed_latency_s = fixed_latency_s
        self._network_latency_s = network_latency_s
        self._upkeep = Upkeep(
            unicast=multicast_group is None,
            keepalive_period_s=keepalive_period_s,
            connect_retry_s=connect_retry_s,
        )
        self._rx = Receiver(
            ServerOrigin(*self._server), self._sequence, self._upkeep, forced_version=version,
            fixed_latency_s=fixed_latency_s, network_latency_s=network_latency_s,
            on_frame=on_frame,
        )  # fmt: skip
        self._clock = clock
        self._loop = ReceiveLoop(self._rx, clock, self._periodic)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._sockets: list[socket.socket] = []
        self._started_s: float | None = None

    # ---- lifecycle -------------------------------------------------------------------------
    def start(self) -> None:
        """Open the sockets and start the receive thread (returns at once)."""
        if self._thread is not None:
            return
        setup = self._setup
        command = open_command_socket(setup.local_interface)
        try:
            data = open_data_socket(setup.local_interface, setup.data_port, setup.multicast_group)
        except OSError:
            command.close()
            raise
        self._sockets = [command, data]
        self._started_s = self._clock()
        self._next_diagnosis_s = self._started_s + FIRST_LOG_S
        self._thread = NamedThread(target=self._run, name="natnet-client", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the thread, say goodbye (unicast) and close the sockets."""
        thread, self._thread = self._thread, None
        self._stop.set()
        if thread is not None:
            thread.join(timeout=2.0)
        if self._sockets and self._setup.multicast_group is None:
            self._send(encode_packet(MessageId.DISCONNECT))
        for sock in self._sockets:
            sock.close()
        self._sockets = []

    def __enter__(self) -> NatNetClient:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def wait_for_server_info(self, timeout_s: float) -> bool:
        """Block up to ``timeout_s`` for the server's answer (for CLIs; the loop never calls it)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self._rx.info is not None:
                return True
            time.sleep(0.01)
        return self._rx.info is not None

    # ---- snapshots -------------------------------------------------------------------------
    def latest_body(self, rigid_body_id: int) -> RigidBodySample | None:
        """The newest sample of this body, or None if it was never seen or left the frames."""
        rx = self._rx
        with rx.lock:
            return rx.latest.get(rigid_body_id)

    @property
    def command_address(self) -> tuple[str, int]:
        """The local (host, port) of the command socket (where unicast frames arrive)."""
        if not self._sockets:
            raise NotConnectedError("NatNet client is not started")
        host, port = self._sockets[0].getsockname()
        return str(host), int(port)

    def server_info(self) -> ServerInfo | None:
        """The server's NAT_SERVERINFO, once it has answered."""
        return self._rx.info

    def model_definitions(self) -> ModelDefinitions | None:
        """The newest model definitions, once received."""
        return self._rx.models

    @property
    def version(self) -> NatNetVersion | None:
        """The bitstream version frames are decoded with."""
        return self._rx.version

    @property
    def wakes(self) -> int:
        """Receive-thread wake-ups (written by that thread alone)."""
        return self._loop.wakes

    def stats(self) -> ClientStats:
        """A snapshot of the counters."""
        now = self._clock()
        rx = self._rx
        seq, origin, upkeep = self._sequence, rx.origin, self._upkeep
        with rx.lock:
            c = dict(rx.counts)
            ids = tuple(sorted(rx.latest))
            last_s = rx.last_frame_s
        return ClientStats(
            packets=c["packets"], frames=c["frames"], gaps=seq.gaps, duplicates=seq.duplicates,
            out_of_order=seq.out_of_order, garbled=c["garbled"],
            undecodable_before_server_info=c["early"], connects_sent=upkeep.connects,
            keepalives_sent=upkeep.keepalives, model_definition_requests=upkeep.model_requests,
            model_definitions_received=c["models"], server_info=rx.info,
            server_version=self.version, last_frame_number=seq.newest,
            last_frame_age_s=None if last_s is None else now - last_s, rigid_body_ids=ids,
            resyncs=seq.resyncs, foreign=origin.foreign, last_foreign_source=origin.last_foreign,
            server_address=origin.host, wakes=self.wakes,
        )  # fmt: skip

    def diagnose(self, rigid_body_id: int | None = None) -> list[str]:
        """Likely causes when no server info or no frames arrive; empty when all is well."""
        if self._started_s is None:
            return ["the client is not started"]
        running_s = self._clock() - self._started_s
        return diagnose(
            self._setup, self.stats(), running_s=running_s, rigid_body_id=rigid_body_id,
            models=self._rx.models,
        )  # fmt: skip

    def latency_of(self, frame: FrameOfData) -> tuple[float, LatencySource]:
        """Estimated mid-exposure-to-reception latency of ``frame`` and where it came from."""
        info = self._rx.info
        clock_hz = info.high_res_clock_hz if info is not None else None
        return estimate_latency(frame, clock_hz, self._fixed_latency_s, self._network_latency_s)

    # ---- the receive thread ----------------------------------------------------------------
    def _send(self, packet: bytes) -> None:
        if not self._sockets:
            raise NotConnectedError("NatNet client is not started")
        try:
            self._sockets[0].sendto(packet, self._server)
        except OSError as exc:  # e.g. no route yet: retried on the next period
            logger.debug("send to %s failed: %s", self._server, exc)

    def _run(self) -> None:
        self._loop.run(self._sockets, self._stop)

    def _periodic(self, now: float) -> None:
        for packet in self._upkeep.due(now, have_server_info=self._rx.info is not None):
            self._send(packet)
        if self._diagnosis_period_s > 0.0 and now >= self._next_diagnosis_s:
            self._next_diagnosis_s = now + self._diagnosis_period_s
            self._log_diagnosis()

    def _log_diagnosis(self) -> None:
        lines = self.diagnose(self._rigid_body_id)
        if lines:
            host, port = self._server
            logger.warning("NatNet server %s:%d: %s", host, port, " ".join(lines))
