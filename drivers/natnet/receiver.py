"""What the NatNet client's receive thread does with each datagram, and the state it keeps.

Frames go through the rigid-body extractor (``drivers.natnet.rigidbodies``): no object per
marker, skeleton or device, no enum per frame. Only a client given an ``on_frame`` callback
(the probe and the tools) decodes frames fully with ``decode_packet``. Everything else
(server info, model definitions) is decoded fully, as it is rare.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Final

from drivers.natnet.frame import FrameOfData
from drivers.natnet.messages import ServerInfo, decode_packet
from drivers.natnet.models import ModelDefinitions
from drivers.natnet.origin import ServerOrigin
from drivers.natnet.protocol import FrameParams, MessageId, NatNetDecodeError, NatNetVersion
from drivers.natnet.rigidbodies import BodyExtractor, BodyFrame, extractor_for
from drivers.natnet.samples import RigidBodySample, latency_from_ticks, samples_from
from drivers.natnet.sequence import FrameSequence, Verdict
from drivers.natnet.upkeep import Upkeep

__all__ = ["FrameCallback", "Receiver"]

logger = logging.getLogger(__name__)

FrameCallback = Callable[[FrameOfData, float], None]
_FRAME_ID: Final = int(MessageId.FRAME_OF_DATA)
_MODELS_CHANGED: Final = int(FrameParams.MODELS_CHANGED)
_BEFORE_INFO: Final = NatNetVersion(3, 0)  # only server info matters before we know
_DROP: Final = (Verdict.DUPLICATE, Verdict.OUT_OF_ORDER)


def body_frame_of(frame: FrameOfData) -> BodyFrame:
    """The extractor's view of a fully decoded frame (the on_frame path)."""
    bodies = tuple(
        (b.id, *b.position, *b.orientation, b.mean_error or 0.0,
         1 if b.params is None else b.params)
        for b in frame.rigid_bodies
    )  # fmt: skip
    return BodyFrame(
        frame.frame_number, bodies, frame.timestamp_s,
        frame.mid_exposure_ticks, frame.transmit_ticks, frame.params,
    )  # fmt: skip


class Receiver:
    """The receive thread's state: it alone calls ``datagram`` and ``publish``; other threads
    read ``latest`` and ``last_frame_s`` under ``lock`` and the int counters bare.

    forced_version: decode with this bitstream instead of the server info's.
    fixed_latency_s, network_latency_s, on_frame: as NatNetClient's.
    """

    def __init__(
        self,
        origin: ServerOrigin,
        sequence: FrameSequence,
        upkeep: Upkeep,
        *,
        forced_version: NatNetVersion | None,
        fixed_latency_s: float,
        network_latency_s: float,
        on_frame: FrameCallback | None,
    ) -> None:
        self.origin, self.sequence, self.upkeep = origin, sequence, upkeep
        self.forced_version = forced_version
        self._fixed_latency_s, self._network_latency_s = fixed_latency_s, network_latency_s
        self._on_frame = on_frame
        self.lock = threading.Lock()
        self.latest: dict[int, RigidBodySample] = {}
        self.last_frame_s: float | None = None
        self.info: ServerInfo | None = None
        self.models: ModelDefinitions | None = None
        self.counts = dict.fromkeys(("packets", "frames", "garbled", "early", "models"), 0)
        self._version: NatNetVersion | None = None
        self._extractor: BodyExtractor | None = None
        self._clock_hz: int | None = None
        if forced_version is not None:
            self._use_version(forced_version)

    @property
    def version(self) -> NatNetVersion | None:
        """The bitstream version frames are decoded with."""
        return self._version

    def _use_version(self, version: NatNetVersion) -> None:
        try:
            self._extractor = extractor_for(version)
        except NatNetDecodeError as exc:  # frames of it will not decode: counted as garbled
            logger.warning("NatNet %s: %s", version, exc)
            self._extractor = None
        self._version = version

    def datagram(self, data: bytes | bytearray, length: int, source: object, received_s: float
                 ) -> BodyFrame | None:  # fmt: skip
        """Handle ``data[:length]`` from ``source``; the frame to publish if it is a new one."""
        self.counts["packets"] += 1
        is_frame = length >= 2 and data[0] == _FRAME_ID and data[1] == 0
        if not self.origin.admits_kind(source, is_frame=is_frame):
            return None
        if not is_frame:
            self._message(bytes(data[:length]))
            return None
        if self._version is None:
            self.counts["early"] += 1
            return None
        full: FrameOfData | None = None
        try:
            if self._on_frame is not None:
                decoded = decode_packet(bytes(data[:length]), self._version)
                if not isinstance(decoded, FrameOfData):  # a frame id decodes to a frame
                    raise NatNetDecodeError("not a frame of data")
                full, bodies = decoded, body_frame_of(decoded)
            elif self._extractor is not None:
                bodies = self._extractor.from_packet(data, length)
            else:
                raise NatNetDecodeError(f"NatNet {self._version} frames are not supported")
        except NatNetDecodeError as exc:
            self.counts["garbled"] += 1
            logger.debug("dropped a garbled frame: %s", exc)
            return None
        verdict = self.sequence.admit(bodies.frame_number)
        if verdict in _DROP:
            return None
        if verdict is Verdict.RESYNC:
            logger.info("NatNet frame numbering resynchronised at frame %d", bodies.frame_number)
        self.counts["frames"] += 1
        if bodies.params is not None and bodies.params & _MODELS_CHANGED:
            self.upkeep.want_models = True
        if self._on_frame is not None and full is not None:
            self._on_frame(full, received_s)
        return bodies

    def _message(self, data: bytes) -> None:
        try:
            message = decode_packet(data, self._version or _BEFORE_INFO)
        except NatNetDecodeError as exc:
            self.counts["garbled"] += 1
            logger.debug("dropped a garbled packet: %s", exc)
            return
        if isinstance(message, ServerInfo):
            if self.info is None:
                logger.info("server %s %s streams NatNet %s", message.name, message.app_version,
                            message.version)  # fmt: skip
                self.upkeep.want_models = True
            self.info = message
            self._clock_hz = message.high_res_clock_hz
            if self.forced_version is None and message.version != self._version:
                self._use_version(message.version)
        elif isinstance(message, ModelDefinitions):
            self.models = message
            self.counts["models"] += 1

    def publish(self, bodies: BodyFrame, received_s: float) -> None:
        """Make ``bodies`` the newest frame: one sample per rigid body, by streaming id."""
        latency_s, source = latency_from_ticks(
            bodies.mid_exposure_ticks, bodies.transmit_ticks, self._clock_hz,
            self._fixed_latency_s, self._network_latency_s,
        )  # fmt: skip
        samples = samples_from(bodies, received_s, latency_s, source, self._version)
        with self.lock:
            # Bodies missing from the newest frame were removed or disabled in Motive.
            self.latest = samples
            self.last_frame_s = received_s
