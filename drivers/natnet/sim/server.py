"""MotiveServer: a simulated OptiTrack Motive that streams one rigid body over real UDP.

One thread serves the command socket (connect, discovery, keep-alive, requests, model
definitions, echo) and produces frame n at ``start + n / rate_hz`` from the truth
source, sending it ``latency_s`` later to every registered unicast client or to the
multicast group. Faults (noise, dropouts, drops, duplicates, reorders, silences,
rigid-body removal) come from one seeded generator or from method calls.
"""

from __future__ import annotations

import heapq
import logging
import selectors
import socket
import threading
import time
from collections.abc import Callable
from typing import Final

from drivers.hal import Pose2D
from drivers.natnet.frame_codec import write_frame
from drivers.natnet.messages import (
    ConnectRequest,
    EchoRequest,
    RawMessage,
    Request,
    ServerInfo,
    decode_packet,
    encode_echo_response,
    encode_packet,
    encode_response,
    encode_server_info,
)
from drivers.natnet.models import ModelDefinitions
from drivers.natnet.models_codec import write_model_definitions
from drivers.natnet.protocol import (
    DEFAULT_MULTICAST_GROUP,
    SUPPORTED_VERSIONS,
    MessageId,
    NatNetDecodeError,
    NatNetVersion,
)
from drivers.natnet.sim.faults import Delivery, FaultOptions, Faults
from drivers.natnet.sim.scene import Scene
from drivers.natnet.sim.truth import TruthSource, sample_truth

__all__ = ["MotiveServer", "TruthLog"]

logger = logging.getLogger(__name__)

TruthLog = Callable[[int, float, Pose2D], None]
APP_VERSION: Final = (3, 1, 0, 0)
MAX_CATCH_UP_FRAMES: Final = 5
MODELS_CHANGED_FRAMES: Final = 3
MARKERS_IN_BODY: Final = (
    (0.08, 0.0, 0.0),
    (-0.06, 0.0, 0.06),
    (-0.06, 0.0, -0.06),
    (0.0, 0.05, 0.0),
)
_CONSTANT_REPLIES: Final[dict[str, int | float]] = {
    "UnitsToMillimeters": 1000.0, "CurrentMode": 0, "AnalogSamplesPerMocapFrame": 0,
    "TimelinePlay": 0, "TimelineStop": 0, "LiveMode": 0, "SubscribedDataOnly": 0,
}  # fmt: skip
_ACCEPTED_PREFIXES: Final = ("SetPlaybackCurrentFrame,", "SubscribeToData,", "SubscribeByID,")


class MotiveServer:
    """A simulated Motive server on ``host`` (loopback in tests).

    truth: a DiffDrivePlant (its current pose is streamed), an object with
    ``pose_at(t_s)`` (called with each frame's time since start), or a zero-argument
    callable returning Pose2D. command_port 0 picks a free port (see ``command_address``).
    data_port: the multicast destination port (and what server info announces).
    version: the bitstream version streamed (a unicast client may switch it with
    "Bitstream,X.Y"). client_timeout_s: unicast clients silent this long are dropped.
    truth_log: called with (frame number, frame time, true pose) for every frame produced.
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
    ) -> None:
        self._version = version if isinstance(version, NatNetVersion) else NatNetVersion(*version)
        if self._version not in SUPPORTED_VERSIONS:
            raise ValueError(f"unsupported NatNet version {self._version}")
        if not 0.0 < rate_hz <= 1000.0:
            raise ValueError(f"rate_hz must be in (0, 1000], got {rate_hz}")
        if latency_s < 0.0 or client_timeout_s <= 0.0:
            raise ValueError("latency_s must be >= 0 and client_timeout_s > 0")
        self._truth = truth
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
        )  # fmt: skip
        self._clients: dict[tuple[str, int], float] = {}
        self._pending: list[tuple[float, int, bytes]] = []  # (send time, sequence, packet)
        self._held: bytes | None = None
        self._sequence = 0
        self._frame_number = 0
        self._last_frame_packet: bytes | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._command: socket.socket | None = None
        self._data: socket.socket | None = None
        self._start_s = 0.0
        self.frames_produced = 0
        self.frames_sent = 0
        self.garbled_requests = 0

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
        self._start_s = time.monotonic()
        self._thread = threading.Thread(target=self._run, name="motive-sim", daemon=True)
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

    def clients(self) -> tuple[tuple[str, int], ...]:
        """Registered unicast clients."""
        return tuple(self._clients)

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

    # ---- the thread ------------------------------------------------------------------------
    def _run(self) -> None:
        selector = selectors.DefaultSelector()
        if self._command is None:
            return
        selector.register(self._command, selectors.EVENT_READ)
        period_s = 1.0 / self._rate_hz
        try:
            while not self._stop.is_set():
                now = self.time_s()
                due_s = self._frame_number * period_s
                wake_s = min(due_s, self._pending[0][0]) if self._pending else due_s
                for _ in selector.select(max(0.0, min(wake_s - now, 0.05))):
                    self._serve_commands()
                now = self.time_s()
                self._produce_frames(now, period_s)
                self._send_due(now)
        finally:
            selector.close()

    def _produce_frames(self, now: float, period_s: float) -> None:
        behind = int(now / period_s) - self._frame_number + 1
        if behind > MAX_CATCH_UP_FRAMES:  # stalled: skip frames, as a camera would not wait
            self._frame_number += behind - MAX_CATCH_UP_FRAMES
        while self._frame_number * period_s <= now:
            t_s = self._frame_number * period_s
            truth = sample_truth(self._truth, t_s)
            if self._truth_log is not None:
                self._truth_log(self._frame_number, t_s, truth)
            frame = self._scene.frame(self._frame_number, t_s, truth)
            self._frame_number += 1
            self.frames_produced += 1
            packet = encode_packet(MessageId.FRAME_OF_DATA, write_frame(frame, self._version))
            self._last_frame_packet = packet
            if self.faults.silent(t_s):
                continue
            self._schedule(t_s + self._latency_s, packet)

    def _schedule(self, send_s: float, packet: bytes) -> None:
        fate = self.faults.delivery()
        if fate is Delivery.DROP:
            return
        if fate is Delivery.REORDER and self._held is None:
            self._held = packet
            return
        copies = [packet, packet] if fate is Delivery.DUPLICATE else [packet]
        if self._held is not None:
            copies.append(self._held)
            self._held = None
        for copy in copies:
            self._sequence += 1
            heapq.heappush(self._pending, (send_s, self._sequence, copy))

    def _send_due(self, now: float) -> None:
        while self._pending and self._pending[0][0] <= now:
            _, _, packet = heapq.heappop(self._pending)
            self._broadcast(packet, now)

    def _broadcast(self, packet: bytes, now: float) -> None:
        if self._data is None:
            return
        if self._group is not None:
            targets = [(self._group, self._data_port)]
        else:
            expired = [
                a for a, seen in self._clients.items() if now - seen > self._client_timeout_s
            ]
            for address in expired:
                logger.info("unicast client %s timed out", address)
                del self._clients[address]
            targets = list(self._clients)
        for target in targets:
            try:
                self._data.sendto(packet, target)
                self.frames_sent += 1
            except OSError as exc:
                logger.debug("send to %s failed: %s", target, exc)

    def _serve_commands(self) -> None:
        while self._command is not None:
            try:
                data, address = self._command.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return
            except OSError as exc:
                logger.debug("command receive failed: %s", exc)
                return
            try:
                self._answer(data, address)
            except NatNetDecodeError as exc:
                self.garbled_requests += 1
                logger.debug("garbled request from %s: %s", address, exc)

    def _reply(self, packet: bytes, address: tuple[str, int]) -> None:
        if self._command is not None:
            try:
                self._command.sendto(packet, address)
            except OSError as exc:
                logger.debug("reply to %s failed: %s", address, exc)

    def _answer(self, data: bytes, address: tuple[str, int]) -> None:
        message = decode_packet(data, self._version)
        now = self.time_s()
        if isinstance(message, ConnectRequest):
            if data[0] == MessageId.CONNECT:
                self._clients[address] = now
            self._reply(encode_server_info(self.server_info()), address)
        elif isinstance(message, Request):
            self._reply(self._request(message.command), address)
        elif isinstance(message, EchoRequest):
            ticks = int((now + 1.0) * self._clock_hz)
            self._reply(encode_echo_response(message.client_timestamp, ticks), address)
        elif isinstance(message, RawMessage):
            kind = message.message_id
            if kind == MessageId.KEEP_ALIVE and address in self._clients:
                self._clients[address] = now
            elif kind == MessageId.DISCONNECT:
                self._clients.pop(address, None)
            elif kind == MessageId.REQUEST_MODEL_DEF:
                payload = write_model_definitions(self.model_definitions(), self._version)
                self._reply(encode_packet(MessageId.MODEL_DEF, payload), address)
            elif kind == MessageId.REQUEST_FRAME_OF_DATA and self._last_frame_packet:
                self._reply(self._last_frame_packet, address)

    def _request(self, command: str) -> bytes:
        if command == "FrameRate":
            return encode_response(float(self._rate_hz))
        if command == "Bitstream":
            return encode_response(f"Bitstream,{self._version}")
        if command.startswith("Bitstream,"):
            try:
                wanted = NatNetVersion.parse(command.split(",", 1)[1])
            except ValueError:
                wanted = None
            if wanted in SUPPORTED_VERSIONS and self._group is None:
                self._version = wanted
                return encode_response(0)
            return encode_response(1)
        if command in _CONSTANT_REPLIES:
            return encode_response(_CONSTANT_REPLIES[command])
        if command.startswith(_ACCEPTED_PREFIXES):
            return encode_response(0)
        return encode_packet(MessageId.UNRECOGNIZED_REQUEST, command.encode()[:255] + b"\0")
