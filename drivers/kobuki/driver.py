"""KobukiBase: the Kobuki serial driver (reception thread, watchdog, reconnection, odometry)."""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from drivers.errors import DriverError
from drivers.hal import DriveCommand, Port, Pose2D
from drivers.kobuki.commands import (
    BaseControl,
    Command,
    GetControllerGain,
    RequestExtra,
    encode_packet,
)
from drivers.kobuki.convert import speed_radius_from_velocity
from drivers.kobuki.events import EventDetector, EventKind, KobukiEvent
from drivers.kobuki.feedback import ControllerInfo, FeedbackPacket, decode_feedback
from drivers.kobuki.odometry import Odometry, OdometryIntegrator
from drivers.kobuki.parser import PacketParser
from drivers.kobuki.protocol import FIRMWARE_WHEEL_BASE_M, ExtraFlag, KobukiFrameError
from drivers.kobuki.state import KobukiFeedback, KobukiHealth, feedback_from_packet

__all__ = ["KobukiBase"]

logger = logging.getLogger(__name__)

_STOP = BaseControl(0, 0)
_VERSION_FLAGS = ExtraFlag.HARDWARE_VERSION | ExtraFlag.FIRMWARE_VERSION | ExtraFlag.UDID


class KobukiBase:
    """A Kobuki base behind a byte port; satisfies drivers.hal.DriveSink.

    open_port: called (on the reception thread) to open the port, again after every loss.
    watchdog_s: without a fresh command() for this long, the base is commanded to stop.
    stream_timeout_s: without valid feedback for this long the base counts as offline;
    after reopen_silence_s of silence the port is closed and opened again.
    reconnect_initial_s, reconnect_max_s: backoff between failed opens (doubling).
    resend_period_s: the current command is re-sent this often (the firmware latches it).
    request_period_s: versions, UDID and controller gain are requested this often until
    answered (again after each reconnect).
    wheel_base_m: used to build (speed, radius); the firmware decodes with 0.230.
    odometry_wheel_base_m, use_gyro_heading: see OdometryIntegrator.
    on_feedback: called on the reception thread with every decoded packet; must not block.
    """

    def __init__(  # noqa: PLR0913
        self,
        open_port: Callable[[], Port],
        *,
        watchdog_s: float = 0.5,
        stream_timeout_s: float = 0.2,
        reopen_silence_s: float = 1.0,
        reconnect_initial_s: float = 0.05,
        reconnect_max_s: float = 0.5,
        resend_period_s: float = 0.1,
        request_period_s: float = 0.5,
        wheel_base_m: float = FIRMWARE_WHEEL_BASE_M,
        odometry_wheel_base_m: float = FIRMWARE_WHEEL_BASE_M,
        use_gyro_heading: bool = True,
        max_events: int = 1000,
        on_feedback: Callable[[KobukiFeedback], None] | None = None,
    ) -> None:
        if not 0.0 < watchdog_s <= 0.5:
            raise ValueError(f"watchdog_s must be in (0, 0.5], got {watchdog_s}")
        if not (0.0 < reconnect_initial_s <= reconnect_max_s):
            raise ValueError("need 0 < reconnect_initial_s <= reconnect_max_s")
        self._opener = open_port
        self._on_feedback = on_feedback
        self._watchdog_s = watchdog_s
        self._stream_timeout_s = stream_timeout_s
        self._reopen_silence_s = max(reopen_silence_s, stream_timeout_s)
        self._backoff = (reconnect_initial_s, reconnect_max_s)
        self._resend_period_s = resend_period_s
        self._request_period_s = request_period_s
        self._wheel_base_m = wheel_base_m
        self._lock = threading.Lock()
        self._wake = threading.Condition(self._lock)
        self._write_lock = threading.Lock()
        self._closing = threading.Event()
        self._port: Port | None = None
        self._port_broken = False
        self._ever_connected = False
        self._parser = PacketParser()
        self._odometry = OdometryIntegrator(
            wheel_base_m=odometry_wheel_base_m, use_gyro_heading=use_gyro_heading
        )
        self._detector = EventDetector()
        self._events: deque[KobukiEvent] = deque(maxlen=max_events)
        self._latest: KobukiFeedback | None = None
        self._online = False
        self._last_rx_s: float | None = None
        self._connected_s = 0.0
        self._command = _STOP
        self._command_s = -math.inf
        self._fresh = False
        self._sent: BaseControl | None = None
        self._sent_s = -math.inf
        self._requested_s = -math.inf
        self._need_versions = True
        self._need_gain = True
        self._versions: dict[str, str] = {}
        self._gain: ControllerInfo | None = None
        self._reconnects = 0
        self._write_errors = 0
        self._undecodable = 0
        self._last_error: str | None = None
        self._rx = threading.Thread(target=self._rx_loop, name="kobuki-rx", daemon=True)
        self._tx = threading.Thread(target=self._tx_loop, name="kobuki-tx", daemon=True)
        self._rx.start()
        self._tx.start()

    @classmethod
    def from_url(cls, url: str, **kwargs: Any) -> KobukiBase:
        """A driver for a pyserial URL: a device or pty path, ``loop://``, ``spy://...``."""
        from drivers.serial_port import open_port

        return cls(lambda: open_port(url), **kwargs)

    # -- the DriveSink interface -------------------------------------------------------

    def command(self, cmd: DriveCommand) -> None:
        """Command a body velocity (converted as the official driver does); never blocks."""
        if not (math.isfinite(cmd.v_mps) and math.isfinite(cmd.omega_radps)):
            logger.warning("non-finite command %r replaced by a stop", cmd)
            base = _STOP
        else:
            base = BaseControl(
                *speed_radius_from_velocity(
                    cmd.v_mps, cmd.omega_radps, wheel_base_m=self._wheel_base_m
                )
            )
        with self._wake:
            self._command, self._command_s, self._fresh = base, time.monotonic(), True
            self._wake.notify()

    def stop(self) -> None:
        self.command(DriveCommand(0.0, 0.0))

    def close(self) -> None:
        """Send an explicit stop, stop the threads and close the port. Idempotent."""
        if self._closing.is_set():
            return
        self._closing.set()
        with self._wake:
            self._wake.notify()
        self._tx.join(timeout=2.0)
        self._rx.join(timeout=2.0)
        with self._lock:
            port, self._port = self._port, None
        if port is not None:
            self._write(port, encode_packet(_STOP))
            flush = getattr(port, "flush", None)
            try:
                if flush is not None:
                    flush()
                port.close()
            except OSError as exc:
                logger.warning("closing the port: %s", exc)

    def __enter__(self) -> KobukiBase:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    # -- readings --------------------------------------------------------------------

    def latest(self) -> KobukiFeedback | None:
        with self._lock:
            return self._latest

    def odometry(self) -> Odometry:
        with self._lock:
            return self._odometry.current()

    def reset_odometry(self, pose: Pose2D | None = None) -> None:
        with self._lock:
            self._odometry.reset(pose or Pose2D(0.0, 0.0, 0.0))

    def events(self) -> list[KobukiEvent]:
        """Drain the edge events seen since the last call, oldest first."""
        with self._lock:
            out = list(self._events)
            self._events.clear()
            return out

    def health(self) -> KobukiHealth:
        now = time.monotonic()
        stats = self._parser.stats()
        with self._lock:
            return KobukiHealth(
                online=self._online,
                connected=self._port is not None,
                last_feedback_age_s=None if self._last_rx_s is None else now - self._last_rx_s,
                packets_ok=stats.packets,
                packets_dropped=stats.dropped,
                garbage_bytes=stats.garbage_bytes,
                undecodable_subpayloads=self._undecodable,
                reconnects=self._reconnects,
                write_errors=self._write_errors,
                hardware_version=self._versions.get("hardware"),
                firmware_version=self._versions.get("firmware"),
                udid=self._versions.get("udid"),
                controller_gain=self._gain,
                last_error=self._last_error,
            )

    def wait_online(self, timeout_s: float) -> bool:
        """Block until valid feedback flows (for start-up and tests); False on timeout."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                if self._online:
                    return True
            time.sleep(0.005)
        return False

    # -- reception thread ------------------------------------------------------------

    def _rx_loop(self) -> None:
        delay_s = self._backoff[0]
        while not self._closing.is_set():
            port = self._port
            if port is None:
                if self._connect():
                    delay_s = self._backoff[0]
                else:
                    self._closing.wait(delay_s)
                    delay_s = min(2.0 * delay_s, self._backoff[1])
                continue
            try:
                waiting = int(getattr(port, "in_waiting", 0) or 0)
                data = port.read(max(1, waiting))
            except (OSError, TypeError, ValueError) as exc:
                # pyserial raises SerialException (an OSError) on unplug; TypeError and
                # ValueError come from its posix backend when the fd vanished under it.
                self._lose_port(f"read failed: {exc}")
                continue
            now = time.monotonic()
            if data:
                for payload in self._parser.feed(data):
                    feedback = self._handle(payload, time.monotonic())
                    if feedback is not None and self._on_feedback is not None:
                        self._on_feedback(feedback)
            self._check_stream(now)

    def _connect(self) -> bool:
        try:
            port = self._opener()
        except (DriverError, OSError, ValueError) as exc:
            with self._lock:
                self._last_error = f"open failed: {exc}"
            logger.debug("open failed: %s", exc)
            return False
        reset = getattr(port, "reset_input_buffer", None)
        try:
            if reset is not None:
                reset()  # stale bytes queued while nobody was reading
        except OSError as exc:
            logger.debug("reset_input_buffer: %s", exc)
        with self._lock:
            self._port, self._port_broken = port, False
            self._connected_s = time.monotonic()
            if self._ever_connected:
                self._reconnects += 1
            self._ever_connected = True
            self._need_versions = self._need_gain = True
            self._requested_s = -math.inf
            self._sent = None
            self._parser.reset()
            self._odometry.rereference()
        logger.info("port open")
        return True

    def _lose_port(self, reason: str) -> None:
        with self._lock:
            port, self._port = self._port, None
            self._last_error = reason
            self._set_offline(time.monotonic(), reason)
        logger.warning("kobuki link lost: %s", reason)
        if port is not None:
            try:
                port.close()
            except OSError as exc:
                logger.debug("close after loss: %s", exc)

    def _check_stream(self, now: float) -> None:
        with self._lock:
            broken = self._port_broken
            last = self._last_rx_s if self._last_rx_s is not None else self._connected_s
            since = max(last, self._connected_s)
            if self._online and now - since > self._stream_timeout_s:
                self._set_offline(now, f"no feedback for {now - since:.2f} s")
        if broken:
            self._lose_port("write failed")
        elif now - since > self._reopen_silence_s:
            self._lose_port(f"silent for {now - since:.2f} s, reopening")

    def _set_offline(self, now: float, reason: str) -> None:
        if self._online:
            self._online = False
            self._events.append(KobukiEvent(EventKind.OFFLINE, now, reason))

    def _handle(self, payload: bytes, now: float) -> KobukiFeedback | None:
        try:
            packet = decode_feedback(payload)
        except KobukiFrameError as exc:
            with self._lock:
                self._undecodable += 1
            logger.debug("undecodable payload: %s", exc)
            return None
        with self._lock:
            self._undecodable += len(packet.unknown_ids) + len(packet.bad_length_ids)
            self._absorb_replies(packet)
            basic = packet.basic
            if basic is None:
                return None
            self._last_rx_s = now
            if not self._online:
                self._online = True
                self._events.append(KobukiEvent(EventKind.ONLINE, now, "feedback flowing"))
                self._wake.notify()
            self._latest = feedback_from_packet(basic, packet, now)
            self._odometry.update(basic, packet.inertial, now)
            self._events.extend(self._detector.update(basic, now))
            return self._latest

    def _absorb_replies(self, packet: FeedbackPacket) -> None:
        if packet.hardware_version is not None:
            self._versions["hardware"] = str(packet.hardware_version)
        if packet.firmware_version is not None:
            self._versions["firmware"] = str(packet.firmware_version)
        if packet.udid is not None:
            self._versions["udid"] = str(packet.udid)
            self._need_versions = False
        if packet.controller_info is not None:
            self._gain = packet.controller_info
            self._need_gain = False

    # -- transmission thread ---------------------------------------------------------

    def _tx_loop(self) -> None:
        while not self._closing.is_set():
            with self._wake:
                if not self._fresh:
                    self._wake.wait(timeout=0.02)
                packet = self._due_packet(time.monotonic())
                port = self._port
            if packet and port is not None and not self._write(port, packet):
                with self._lock:
                    self._port_broken = True

    def _due_packet(self, now: float) -> bytes:
        """The bytes to send now (called with the lock held); empty if nothing is due."""
        if self._port is None or self._closing.is_set():
            return b""
        wanted = self._command if now - self._command_s <= self._watchdog_s else _STOP
        self._fresh = False
        commands: list[Command] = []
        # Like the official driver, say nothing but "stop" until the base is alive.
        due = wanted != self._sent or now - self._sent_s >= self._resend_period_s
        if due and (self._online or wanted == _STOP):
            if wanted == _STOP and self._sent not in (None, _STOP) and wanted != self._command:
                logger.info("command watchdog: no command for %.2f s, stopping", self._watchdog_s)
            commands.append(wanted)
            self._sent, self._sent_s = wanted, now
        if self._online and now - self._requested_s >= self._request_period_s:
            if self._need_versions:
                commands.append(RequestExtra(_VERSION_FLAGS))
            if self._need_gain:
                commands.append(GetControllerGain())
            self._requested_s = now
        # One sub-payload per packet, as the official driver writes them.
        return b"".join(encode_packet(c) for c in commands)

    def _write(self, port: Port, data: bytes) -> bool:
        try:
            with self._write_lock:
                port.write(data)
        except (OSError, TypeError, ValueError) as exc:
            with self._lock:
                self._write_errors += 1
                self._last_error = f"write failed: {exc}"
            logger.warning("write failed: %s", exc)
            return False
        return True
