"""KobukiBase: the Kobuki serial driver (reception thread, watchdog, reconnection, odometry)."""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from typing import Any

from drivers.errors import DriverError
from drivers.hal import DriveCommand, Port, Pose2D
from drivers.kobuki.commands import BaseControl, encode_packet
from drivers.kobuki.convert import speed_radius_from_velocity
from drivers.kobuki.events import KobukiEvent
from drivers.kobuki.odometry import Odometry, OdometryIntegrator
from drivers.kobuki.parser import PacketParser
from drivers.kobuki.protocol import FIRMWARE_WHEEL_BASE_M
from drivers.kobuki.scheduler import STOP as _STOP
from drivers.kobuki.scheduler import CommandScheduler
from drivers.kobuki.state import KobukiFeedback, KobukiHealth
from drivers.kobuki.tracker import FeedbackTracker

__all__ = ["KobukiBase"]

logger = logging.getLogger(__name__)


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
        self._stream_timeout_s = stream_timeout_s
        self._reopen_silence_s = max(reopen_silence_s, stream_timeout_s)
        self._backoff = (reconnect_initial_s, reconnect_max_s)
        self._wheel_base_m = wheel_base_m
        self._lock = threading.Lock()
        self._wake = threading.Condition(self._lock)
        self._write_lock = threading.Lock()
        self._closing = threading.Event()
        self._port: Port | None = None
        self._port_broken = False
        self._ever_connected = False
        self._parser = PacketParser()
        self._state = FeedbackTracker(
            OdometryIntegrator(
                wheel_base_m=odometry_wheel_base_m, use_gyro_heading=use_gyro_heading
            ),
            max_events=max_events,
        )
        self._connected_s = 0.0
        self._schedule = CommandScheduler(
            watchdog_s=watchdog_s,
            resend_period_s=resend_period_s,
            request_period_s=request_period_s,
        )
        self._fresh = False
        self._reconnects = 0
        self._write_errors = 0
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
            self._schedule.set_command(base, time.monotonic())
            self._fresh = True
            self._wake.notify()

    def stop(self) -> None:
        self.command(DriveCommand(0.0, 0.0))

    def close(self) -> None:
        """Send an explicit stop, stop the threads and close the port. Idempotent."""
        with self._wake:
            if self._closing.is_set():
                return
            self._closing.set()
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
            return self._state.latest

    def odometry(self) -> Odometry:
        with self._lock:
            return self._state.odometry.current()

    def reset_odometry(self, pose: Pose2D | None = None) -> None:
        with self._lock:
            self._state.odometry.reset(pose or Pose2D(0.0, 0.0, 0.0))

    def events(self) -> list[KobukiEvent]:
        """Drain the edge events seen since the last call, oldest first."""
        with self._lock:
            return self._state.drain_events()

    def health(self) -> KobukiHealth:
        now = time.monotonic()
        stats = self._parser.stats()
        st = self._state
        with self._lock:
            return KobukiHealth(
                online=st.online,
                connected=self._port is not None,
                last_feedback_age_s=None if st.last_rx_s is None else now - st.last_rx_s,
                packets_ok=stats.packets,
                packets_dropped=stats.dropped,
                garbage_bytes=stats.garbage_bytes,
                undecodable_subpayloads=st.undecodable,
                reconnects=self._reconnects,
                write_errors=self._write_errors,
                hardware_version=st.hardware_version,
                firmware_version=st.firmware_version,
                udid=st.udid,
                controller_gain=st.controller_gain,
                last_error=self._last_error,
            )

    def wait_online(self, timeout_s: float) -> bool:
        """Block until valid feedback flows (for start-up and tests); False on timeout."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                if self._state.online:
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
                        self._notify(feedback)
            self._check_stream(now)

    def _notify(self, feedback: KobukiFeedback) -> None:
        try:
            if self._on_feedback is not None:
                self._on_feedback(feedback)
        except Exception:
            # A faulty callback must not stop reception (and with it the watchdog's view).
            logger.exception("on_feedback callback failed")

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
            self._schedule.on_connect()
            self._parser.reset()
            self._state.on_connect()
        logger.info("port open")
        return True

    def _lose_port(self, reason: str) -> None:
        with self._lock:
            port, self._port = self._port, None
            self._last_error = reason
            self._state.set_offline(time.monotonic(), reason)
        logger.warning("kobuki link lost: %s", reason)
        if port is not None:
            try:
                port.close()
            except OSError as exc:
                logger.debug("close after loss: %s", exc)

    def _check_stream(self, now: float) -> None:
        with self._lock:
            broken = self._port_broken
            last = self._state.last_rx_s
            since = self._connected_s if last is None else max(last, self._connected_s)
            if self._state.online and now - since > self._stream_timeout_s:
                self._state.set_offline(now, f"no feedback for {now - since:.2f} s")
        if broken:
            self._lose_port("write failed")
        elif now - since > self._reopen_silence_s:
            self._lose_port(f"silent for {now - since:.2f} s, reopening")

    def _handle(self, payload: bytes, now: float) -> KobukiFeedback | None:
        with self._lock:
            was_online = self._state.online
            feedback = self._state.absorb(payload, now)
            self._schedule.need_versions = self._state.udid is None
            self._schedule.need_gain = self._state.controller_gain is None
            if self._state.online and not was_online:
                self._wake.notify()  # send the current command at once
            return feedback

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
        self._fresh = False
        if self._port is None or self._closing.is_set():
            return b""
        # One sub-payload per packet, as the official driver writes them.
        commands = self._schedule.due(now, online=self._state.online)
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
