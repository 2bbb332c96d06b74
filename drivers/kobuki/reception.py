"""The Kobuki driver's reception thread: opens, reads and closes the port, decodes what it
reads under the driver's lock, and notices silence (drivers.kobuki.driver.KobukiBase mixes
it in; the state it touches is the driver's, declared here for the type checker).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

from drivers.kobuki.link import LinkLost, PortLink
from drivers.kobuki.parser import PacketParser
from drivers.kobuki.scheduler import CommandScheduler
from drivers.kobuki.silence import ListeningClock
from drivers.kobuki.standstill import Standstill
from drivers.kobuki.state import KobukiFeedback
from drivers.kobuki.tracker import FeedbackTracker
from drivers.kobuki.transmit import Transmitter

__all__ = ["KobukiReception", "wait_until"]

logger = logging.getLogger("drivers.kobuki.driver")


class KobukiReception:
    """The reception thread's methods (run on ``kobuki-rx`` only)."""

    _on_feedback: Callable[[KobukiFeedback], None] | None
    _stream_timeout_s: float
    _reopen_silence_s: float
    _backoff: tuple[float, float]
    _lock: threading.Lock
    _closing: threading.Event
    _link: PortLink
    _ever_connected: bool
    _parser: PacketParser
    _state: FeedbackTracker
    _clock: ListeningClock
    _read_timeout_s: float
    _standstill: Standstill
    _schedule: CommandScheduler
    _reconnects: int
    _last_error: str | None
    _tx: Transmitter

    def _rx_loop(self) -> None:
        delay_s = self._backoff[0]
        try:
            # Reading goes on while the transmission thread sends its last stop.
            while not (self._closing.is_set() and not self._tx.alive):
                if self._link.connected:
                    self._read_once()
                elif self._closing.is_set():
                    break
                elif self._connect():
                    delay_s = self._backoff[0]
                else:
                    self._closing.wait(delay_s)
                    delay_s = min(2.0 * delay_s, self._backoff[1])
        finally:
            self._link.shutdown()

    def _read_once(self) -> None:
        """One read (one wake per packet while the base streams), then everything it
        brought under one hold of the lock."""
        try:
            read = self._link.read(self._read_timeout_s)
        except LinkLost as exc:
            self._lose_port(str(exc))
            return
        if read is None:
            return
        payloads = self._parser.feed(read.data) if read.data else ()
        heard: list[KobukiFeedback] = []
        with self._lock:
            self._clock.on_read(
                read.started_s, read.ended_s, got_bytes=bool(read.data), timeout_s=read.timeout_s
            )
            for payload in payloads:
                feedback = self._handle(payload, read.ended_s)
                if feedback is not None:
                    heard.append(feedback)
            lost = self._check_stream(read.ended_s)
            self._read_timeout_s = self._clock.read_timeout_s(
                time.monotonic(), self._stream_timeout_s, self._reopen_silence_s
            )
        for feedback in heard:
            self._notify(feedback)
        if lost is not None:
            self._lose_port(lost)

    def _notify(self, feedback: KobukiFeedback) -> None:
        try:
            if self._on_feedback is not None:
                self._on_feedback(feedback)
        except Exception:
            # A faulty callback must not stop reception (and with it the watchdog's view).
            logger.exception("on_feedback callback failed")

    def _connect(self) -> bool:
        error = self._link.open()
        if error is not None:
            with self._lock:
                self._last_error = error
            logger.debug("%s", error)
            return False
        with self._lock:
            self._tx.broken = False
            if self._ever_connected:
                self._reconnects += 1
            self._ever_connected = True
            now = time.monotonic()
            self._clock.on_connect(now)
            self._read_timeout_s = self._clock.read_timeout_s(
                now, self._stream_timeout_s, self._reopen_silence_s
            )
            self._standstill.disarm()  # a new link: the stop must be seen again
            self._schedule.on_connect()
            self._parser.reset()
            self._state.on_connect()
            if self._tx.kick():  # the stop (or command) goes out on the new link at once
                self._tx.ring()
        logger.info("port open")
        return True

    def _lose_port(self, reason: str) -> None:
        with self._lock:
            self._last_error = reason
            self._state.set_offline(time.monotonic(), reason)
        logger.warning("kobuki link lost: %s", reason)
        self._link.close()

    def _check_stream(self, now: float) -> str | None:
        """With the lock held: go offline past the silence limit; why to reopen the port,
        if it must be."""
        limit_s = self._stream_timeout_s
        silence_s = self._clock.silence_s(now)
        if self._state.online and silence_s > limit_s:
            self._state.set_offline(
                now,
                f"feedback silent for {silence_s * 1000:.0f} ms, limit {limit_s * 1000:.0f} ms",
            )
        if self._tx.broken:
            return self._tx.last_error or "write failed"
        if silence_s > self._reopen_silence_s:
            return f"silent for {silence_s:.2f} s, reopening"
        return None

    def _handle(self, payload: bytes, now: float) -> KobukiFeedback | None:
        """With the lock held: absorb one packet; the reading if it had basic sensors and
        someone listens."""
        was_online = self._state.online
        basic = self._state.absorb(payload, now)
        self._schedule.need_versions = self._state.udid is None
        self._schedule.need_gain = self._state.controller_gain is None
        if basic is not None:
            self._clock.on_packet(now)
            self._standstill.update_values(basic, now)
        if self._state.online and not was_online and self._tx.kick():
            self._tx.ring()  # send the current command at once
        if basic is None or self._on_feedback is None:
            return None
        return self._state.latest


def wait_until(predicate: Callable[[], bool], timeout_s: float) -> bool:
    """Poll ``predicate`` until true or ``timeout_s`` passed (for start-up, shutdown, tests)."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.005)
    return True
