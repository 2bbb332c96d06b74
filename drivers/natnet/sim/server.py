"""MotiveServer: a simulated OptiTrack Motive that streams one rigid body over real UDP.

One thread serves the command socket (connect, discovery, keep-alive, requests, model
definitions, echo: ``drivers.natnet.sim.commands``) and streams frame n, exposed at
``start + n / rate_hz``, ``latency_s`` later to every registered unicast client or to the
multicast group. It wakes once per frame, at its send time: the truth is read then and
taken back to the exposure time (``drivers.natnet.sim.truth.TruthReader``), the packet is
one precompiled pack (``drivers.natnet.sim.encoder``). Faults (noise, dropouts, drops,
duplicates, reorders, silences, rigid-body removal) come from one seeded generator or from
method calls.
"""

from __future__ import annotations

import logging
import select
import socket
import threading
import time
from collections.abc import Callable, Sequence
from typing import Final

from drivers.hal import Pose2D
from drivers.natnet.messages import ServerInfo
from drivers.natnet.models import ModelDefinitions
from drivers.natnet.protocol import DEFAULT_MULTICAST_GROUP, SUPPORTED_VERSIONS, NatNetVersion
from drivers.natnet.sim.clients import UnicastClients
from drivers.natnet.sim.commands import CommandChannel
from drivers.natnet.sim.encoder import FrameEncoder
from drivers.natnet.sim.faults import Delivery, FaultOptions, Faults
from drivers.natnet.sim.outbox import Outbox
from drivers.natnet.sim.scene import Scene
from drivers.natnet.sim.truth import TruthReader, TruthSource
from drivers.threads import NamedThread

__all__ = ["MotiveServer", "TruthLog"]

logger = logging.getLogger(__name__)

TruthLog = Callable[[int, float, Pose2D], None]
APP_VERSION: Final = (3, 1, 0, 0)
MAX_CATCH_UP_FRAMES: Final = 5
MAX_WAIT_S: Final = 0.05  # the longest the thread sleeps (stop is noticed this fast)
_SEND: Final = Delivery.SEND


class MotiveServer:
    """A simulated Motive server on ``host`` (loopback in tests).

    truth: a DiffDrivePlant (its current pose is streamed), an object with
    ``pose_at(t_s)`` (called with each frame's time since start), or a zero-argument
    callable returning Pose2D. command_port 0 picks a free port (see ``command_address``).
    data_port: the multicast destination port (and what server info announces).
    version: the bitstream version streamed (a unicast client may switch it with
    "Bitstream,X.Y"). client_timeout_s: unicast clients silent this long are dropped.
    truth_log: called with (frame number, frame time, true pose) for every frame produced.
    more_bodies: (rigid body id, truth) of further bodies streamed in every frame (a fleet).
    """

    def __init__(
        self,
        truth: TruthSource,
        *,
        command_port: int = 1510,
        data_port: int = 1511,
        multicast_group: str | None = None,
        host: str = "127.0.0.1",
        version: NatNetVersion | tuple[int, int] = (4, 1),
        rate_hz: float = 120.0,
        rigid_body_id: int = 1,
        rigid_body_name: str = "qbot",
        height_m: float = 0.12,
        latency_s: float = 0.005,
        seed: int = 0,
        faults: FaultOptions | None = None,
        client_timeout_s: float = 5.0,
        high_res_clock_hz: int = 10_000_000,
        truth_log: TruthLog | None = None,
        more_bodies: Sequence[tuple[int, TruthSource]] = (),
    ) -> None:
        self._version = version if isinstance(version, NatNetVersion) else NatNetVersion(*version)
        if self._version not in SUPPORTED_VERSIONS:
            raise ValueError(f"unsupported NatNet version {self._version}")
        if not 0.0 < rate_hz <= 1000.0:
            raise ValueError(f"rate_hz must be in (0, 1000], got {rate_hz}")
        if latency_s < 0.0 or client_timeout_s <= 0.0:
            raise ValueError("latency_s must be >= 0 and client_timeout_s > 0")
        self._truth = TruthReader(truth)
        self._encoder = FrameEncoder(self._version)
        self._host, self._command_port, self._data_port = host, command_port, data_port
        self._group = multicast_group
        self._rate_hz, self._latency_s = rate_hz, latency_s
        self._client_timeout_s = client_timeout_s
        self._clock_hz = high_res_clock_hz
        self._truth_log = truth_log
        self.faults = Faults(faults or FaultOptions(), seed)
        self._scene = Scene(
            self.faults, rigid_body_id=rigid_body_id, rigid_body_name=rigid_body_name,
            height_m=height_m, latency_s=latency_s, clock_hz=high_res_clock_hz,
            more_bodies=[(i, TruthReader(t)) for i, t in more_bodies],
        )  # fmt: skip
        self._clients = UnicastClients(client_timeout_s)
        self._multicast: tuple[tuple[str, int], ...] = ()
        self._outbox = Outbox()
        self._frame_number = 0
        self._channel = CommandChannel(
            self, self._clients, rate_hz=rate_hz, clock_hz=high_res_clock_hz,
            may_switch=multicast_group is None,
        )  # fmt: skip
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._command: socket.socket | None = None
        self._data: socket.socket | None = None
        self._start_s = 0.0
        self.frames_produced = 0
        self.frames_sent = 0
        self.wakes = 0  # the thread's wake-ups (one per frame when nothing else happens)

    # ---- lifecycle -------------------------------------------------------------------------
    def start(self) -> None:
        """Bind the sockets and start streaming."""
        command = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        command.bind((self._host, self._command_port))
        command.setblocking(False)
        data = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        if self._group is not None:
            data.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton(self._host))
            data.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
            data.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 1)
        data.bind((self._host, 0))
        self._command, self._data = command, data
        if self._group is not None:
            self._multicast = ((self._group, self._data_port),)
        self._start_s = time.monotonic()
        self._thread = NamedThread(target=self._run, name="motive-sim", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop streaming and close the sockets."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        for sock in (self._command, self._data):
            if sock is not None:
                sock.close()
        self._command = self._data = None

    def __enter__(self) -> MotiveServer:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def command_address(self) -> tuple[str, int]:
        """The bound (host, port) of the command socket."""
        if self._command is None:
            raise RuntimeError("server not started")
        host, port = self._command.getsockname()
        return str(host), int(port)

    @property
    def version(self) -> NatNetVersion:
        """The bitstream version being streamed."""
        return self._version

    @property
    def garbled_requests(self) -> int:
        """Datagrams on the command socket that did not decode."""
        return self._channel.garbled

    def clients(self) -> tuple[tuple[str, int], ...]:
        """Registered unicast clients."""
        return self._clients.addresses()

    def time_s(self) -> float:
        """Simulated time: seconds since start()."""
        return time.monotonic() - self._start_s

    # ---- commanded faults ------------------------------------------------------------------
    def dropout(self, duration_s: float) -> None:
        """Clear the tracking-valid bit for ``duration_s`` (the pose freezes)."""
        self.faults.dropout(self.time_s(), duration_s)

    def silence(self, duration_s: float) -> None:
        """Send no frames at all for ``duration_s``."""
        self.faults.silence(self.time_s(), duration_s)

    def remove_body(self) -> None:
        """Take the rigid body out of frames and model definitions (as disabling it in Motive)."""
        self._scene.set_removed(True)

    def restore_body(self) -> None:
        """Put the rigid body back."""
        self._scene.set_removed(False)

    def set_noise(self, enabled: bool) -> None:
        """Switch the configured noise on or off."""
        self.faults.noise_enabled = enabled

    # ---- packets ---------------------------------------------------------------------------
    def server_info(self) -> ServerInfo:
        """The NAT_SERVERINFO this server sends."""
        return ServerInfo(
            "Motive", APP_VERSION, self._version.parts, self._clock_hz, self._data_port,
            self._group is not None, self._group or DEFAULT_MULTICAST_GROUP,
        )  # fmt: skip

    def model_definitions(self) -> ModelDefinitions:
        """The data descriptions of the current scene."""
        return self._scene.model_definitions()

    def switch_version(self, version: NatNetVersion) -> None:
        """Stream ``version`` from the next frame on (a "Bitstream,X.Y" request does this)."""
        self._version = version
        self._encoder = FrameEncoder(version)

    # ---- the thread ------------------------------------------------------------------------
    def _run(self) -> None:
        command = self._command
        if command is None:
            return
        poller = select.poll()
        poller.register(command, select.POLLIN)
        period_s = 1.0 / self._rate_hz
        latency_s = self._latency_s
        while not self._stop.is_set():
            # One wake per frame: at its send time (or a held-back packet's, or a command).
            wake_s = min(self._frame_number * period_s + latency_s, self._outbox.next_s)
            wait_s = min(max(0.0, wake_s - self.time_s()), MAX_WAIT_S)
            if poller.poll(1000.0 * wait_s):  # rounded up to the next ms: never early
                self._channel.serve(command)
            self.wakes += 1
            now = self.time_s()
            self._produce_frames(now, period_s)
            self._send_due(now)

    def _produce_frames(self, now: float, period_s: float) -> None:
        exposed_s = now - self._latency_s  # frames exposed by then are due now
        behind = int(exposed_s / period_s) - self._frame_number + 1
        if behind > MAX_CATCH_UP_FRAMES:  # stalled: skip frames, as a camera would not wait
            self._frame_number += behind - MAX_CATCH_UP_FRAMES
        if self._frame_number * period_s > exposed_s:
            return
        self._truth.read(now)
        while self._frame_number * period_s <= exposed_s:
            t_s = self._frame_number * period_s
            truth = self._truth.at(t_s)
            if self._truth_log is not None:
                self._truth_log(self._frame_number, t_s, truth)
            packet = self._scene.packet(self._frame_number, t_s, truth, self._encoder)
            self._frame_number += 1
            self.frames_produced += 1
            self._channel.last_frame = packet
            if self.faults.silent(t_s):
                continue
            fate, send_s = self.faults.delivery(), t_s + self._latency_s
            if fate is _SEND and send_s <= now and self._outbox.empty:
                self._broadcast(packet, now)  # the usual case, without a queue
            else:
                self._outbox.put(send_s, packet, fate)

    def _send_due(self, now: float) -> None:
        while (packet := self._outbox.pop_due(now)) is not None:
            self._broadcast(packet, now)

    def _broadcast(self, packet: bytes, now: float) -> None:
        if self._data is None:
            return
        if self._multicast:
            targets = self._multicast
        else:
            self._clients.expire(now)
            targets = self._clients.targets
        for target in targets:
            try:
                self._data.sendto(packet, target)
                self.frames_sent += 1
            except OSError as exc:
                logger.debug("send to %s failed: %s", target, exc)
