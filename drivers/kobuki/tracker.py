"""The driver's picture of the base, updated packet by packet: latest reading, odometry,
events, liveness, versions (no I/O, no locking: the driver serialises access)."""

from __future__ import annotations

import logging
from collections import deque

from drivers.kobuki.events import EventDetector, EventKind, KobukiEvent
from drivers.kobuki.feedback import ControllerInfo, FeedbackPacket, decode_feedback
from drivers.kobuki.odometry import OdometryIntegrator
from drivers.kobuki.protocol import KobukiFrameError
from drivers.kobuki.state import KobukiFeedback, feedback_from_packet

__all__ = ["FeedbackTracker"]

logger = logging.getLogger(__name__)


class FeedbackTracker:
    """Absorbs feedback payloads; ``online`` follows the packets carrying basic sensors."""

    def __init__(self, odometry: OdometryIntegrator, *, max_events: int) -> None:
        self.odometry = odometry
        self.latest: KobukiFeedback | None = None
        self.online = False
        self.last_rx_s: float | None = None
        self.undecodable = 0
        self.hardware_version: str | None = None
        self.firmware_version: str | None = None
        self.udid: str | None = None
        self.controller_gain: ControllerInfo | None = None
        self._detector = EventDetector()
        self._events: deque[KobukiEvent] = deque(maxlen=max_events)

    def drain_events(self) -> list[KobukiEvent]:
        out = list(self._events)
        self._events.clear()
        return out

    def on_connect(self) -> None:
        """A new link: the next packet re-references the odometry; replies are asked again."""
        self.odometry.rereference()
        self.udid = None
        self.controller_gain = None

    def set_offline(self, now: float, reason: str) -> None:
        if self.online:
            self.online = False
            self._events.append(KobukiEvent(EventKind.OFFLINE, now, reason))

    def absorb(self, payload: bytes, now: float) -> KobukiFeedback | None:
        """Take one packet payload; returns the new reading if it carried basic sensors."""
        try:
            packet = decode_feedback(payload)
        except KobukiFrameError as exc:
            self.undecodable += 1
            logger.debug("undecodable payload: %s", exc)
            return None
        self.undecodable += len(packet.unknown_ids) + len(packet.bad_length_ids)
        self._absorb_replies(packet)
        basic = packet.basic
        if basic is None:
            return None
        self.last_rx_s = now
        if not self.online:
            self.online = True
            self._events.append(KobukiEvent(EventKind.ONLINE, now, "feedback flowing"))
        self.latest = feedback_from_packet(basic, packet, now)
        self.odometry.update(basic, packet.inertial, now)
        self._events.extend(self._detector.update(basic, now))
        return self.latest

    def _absorb_replies(self, packet: FeedbackPacket) -> None:
        if packet.hardware_version is not None:
            self.hardware_version = str(packet.hardware_version)
        if packet.firmware_version is not None:
            self.firmware_version = str(packet.firmware_version)
        if packet.udid is not None:
            self.udid = str(packet.udid)
        if packet.controller_info is not None:
            self.controller_gain = packet.controller_info
