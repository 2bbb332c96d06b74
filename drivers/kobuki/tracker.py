"""The driver's picture of the base, updated packet by packet: latest reading, odometry,
events, liveness, versions (no I/O, no locking: the driver serialises access).

A packet of a learned layout (drivers.kobuki.layout) is read in one Struct call for what
every packet feeds (odometry, events, the stop confirmation); the full reading
(KobukiFeedback) is built from it only when someone asks for ``latest``. Any other
packet takes the full decode at once.
"""

from __future__ import annotations

import logging
from collections import deque

from drivers.kobuki.events import EventDetector, EventKind, KobukiEvent
from drivers.kobuki.feedback import ControllerInfo, FeedbackPacket, decode_feedback
from drivers.kobuki.layout import (
    ANGLE,
    ANGLE_RATE,
    LEFT_ENCODER,
    RIGHT_ENCODER,
    LayoutCache,
    basic_values,
)
from drivers.kobuki.odometry import OdometryIntegrator
from drivers.kobuki.protocol import KobukiFrameError
from drivers.kobuki.state import KobukiFeedback, feedback_from_packet

__all__ = ["FeedbackTracker"]

logger = logging.getLogger(__name__)


class FeedbackTracker:
    """Absorbs feedback payloads; ``online`` follows the packets carrying basic sensors."""

    def __init__(self, odometry: OdometryIntegrator, *, max_events: int,
                 max_layouts: int = 16) -> None:
        self.odometry = odometry
        self._latest: KobukiFeedback | None = None
        self._latest_payload: bytes | None = None  # decoded into _latest when asked
        self._latest_s = 0.0
        self._layouts = LayoutCache(max_layouts)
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

    @property
    def latest(self) -> KobukiFeedback | None:
        """The newest reading that carried basic sensors (decoded in full on first use)."""
        payload = self._latest_payload
        if payload is not None:
            self._latest_payload = None
            packet = decode_feedback(payload)
            assert packet.basic is not None  # it matched a layout, which holds basic sensors
            self._latest = feedback_from_packet(packet.basic, packet, self._latest_s)
        return self._latest

    def absorb(self, payload: bytes, now: float) -> tuple[int, ...] | None:
        """Take one packet payload; returns the basic sensors' values in BasicSensors field
        order (see drivers.kobuki.layout) if it carried them."""
        layout = self._layouts.find(payload)
        if layout is None:
            return self._absorb_decoded(payload, now)
        values = layout.unpack(payload)
        self._on_reading(now)
        self._latest_payload, self._latest_s = payload, now
        if layout.has_inertial:
            self.odometry.advance(values[0], values[LEFT_ENCODER], values[RIGHT_ENCODER],
                                  values[ANGLE], values[ANGLE_RATE], stamp_s=now)
        else:
            self.odometry.advance(values[0], values[LEFT_ENCODER], values[RIGHT_ENCODER],
                                  None, 0, stamp_s=now)
        events = self._detector.update_values(values, now)
        if events:
            self._events.extend(events)
        return values

    def _absorb_decoded(self, payload: bytes, now: float) -> tuple[int, ...] | None:
        """The full decode, for packets of no learned layout."""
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
        self._on_reading(now)
        self._latest_payload = None
        self._latest = feedback_from_packet(basic, packet, now)
        self.odometry.update(basic, packet.inertial, now)
        values = basic_values(basic)
        self._events.extend(self._detector.update_values(values, now))
        return values

    def _on_reading(self, now: float) -> None:
        self.last_rx_s = now
        if not self.online:
            self.online = True
            self._events.append(KobukiEvent(EventKind.ONLINE, now, "feedback flowing"))

    def _absorb_replies(self, packet: FeedbackPacket) -> None:
        if packet.hardware_version is not None:
            self.hardware_version = str(packet.hardware_version)
        if packet.firmware_version is not None:
            self.firmware_version = str(packet.firmware_version)
        if packet.udid is not None:
            self.udid = str(packet.udid)
        if packet.controller_info is not None:
            self.controller_gain = packet.controller_info
