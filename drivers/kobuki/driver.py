"""KobukiBase: the Kobuki serial driver (reception thread, watchdog, reconnection, odometry)."""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from typing import Any

from drivers.hal import BaseHealth, DriveCommand, Odometry, Port, Pose2D
from drivers.kobuki.commands import BaseControl
from drivers.kobuki.convert import speed_radius_from_velocity
from drivers.kobuki.events import KobukiEvent
from drivers.kobuki.link import PortLink
from drivers.kobuki.odometry import OdometryIntegrator
from drivers.kobuki.parser import PacketParser
from drivers.kobuki.protocol import FIRMWARE_WHEEL_BASE_M
from drivers.kobuki.reception import KobukiReception, wait_until
from drivers.kobuki.scheduler import STOP as _STOP
from drivers.kobuki.scheduler import CommandScheduler
from drivers.kobuki.silence import ListeningClock
from drivers.kobuki.standstill import Standstill
from drivers.kobuki.state import KobukiFeedback, KobukiHealth
from drivers.kobuki.tracker import FeedbackTracker
from drivers.kobuki.transmit import Transmitter
from drivers.threads import NamedThread

__all__ = ["KobukiBase"]

logger = logging.getLogger(__name__)


class KobukiBase(KobukiReception):
    """A Kobuki base behind a byte port; a drivers.hal.Base.

    open_port: called (on the reception thread) to open the port, again after every loss.
    watchdog_s: without a fresh command() for this long, the base is commanded to stop.
    stream_timeout_s: the one silence limit: after this long without valid feedback (as
    heard by a listening reader, see drivers.kobuki.silence) the base counts as offline;
    after reopen_silence_s of silence the port is closed and opened again.
    reconnect_initial_s, reconnect_max_s: backoff between failed opens (doubling).
    resend_period_s: the current command is re-sent this often (the firmware latches it).
    request_period_s: versions, UDID and controller gain are requested this often until
    answered (again after each reconnect).
    stop_confirm_s: close() keeps commanding zero until feedback shows the wheels at rest,
    for at most this long (the real base's 0.2 s dead time plus two packets fit in it).
    wheel_base_m: used to build (speed, radius); the firmware decodes with 0.230.
    odometry_wheel_base_m, use_gyro_heading: see OdometryIntegrator.
    on_feedback: called on the reception thread with every decoded packet; must not block.

    Threads: the port lives in a PortLink (see drivers.kobuki.link): the reception thread
    opens, reads and closes it, the transmission thread alone writes it, and no call from
    the user's thread touches it or blocks on it. Everything else is guarded by ``_lock``.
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
        stop_confirm_s: float = 0.5,
        wheel_base_m: float = FIRMWARE_WHEEL_BASE_M,
        odometry_wheel_base_m: float = FIRMWARE_WHEEL_BASE_M,
        use_gyro_heading: bool = True,
        max_events: int = 1000,
        on_feedback: Callable[[KobukiFeedback], None] | None = None,
    ) -> None:
        if not 0.0 < watchdog_s <= 0.5:
            raise ValueError(f"watchdog_s must be in (0, 0.5], got {watchdog_s}")
        if not stream_timeout_s > 0.0:
            raise ValueError(f"stream_timeout_s must be > 0, got {stream_timeout_s}")
        if not (0.0 < reconnect_initial_s <= reconnect_max_s):
            raise ValueError("need 0 < reconnect_initial_s <= reconnect_max_s")
        self._on_feedback = on_feedback
        self._stream_timeout_s = stream_timeout_s
        self._reopen_silence_s = max(reopen_silence_s, stream_timeout_s)
        self._stop_confirm_s = stop_confirm_s
        self._backoff = (reconnect_initial_s, reconnect_max_s)
        self._wheel_base_m = wheel_base_m
        self._lock = threading.Lock()
        self._closing = threading.Event()
        self._closed = False
        self._link = PortLink(open_port)
        self._ever_connected = False
        self._parser = PacketParser()
        self._state = FeedbackTracker(
            OdometryIntegrator(
                wheel_base_m=odometry_wheel_base_m, use_gyro_heading=use_gyro_heading
            ),
            max_events=max_events,
        )
        # Load may hide a silence until the reopen limit, never longer (drivers.kobuki.silence).
        self._clock = ListeningClock(stall_s=self._reopen_silence_s)
        self._read_timeout_s = 0.0  # reception thread only; set on every open
        self._standstill = Standstill()
        self._schedule = CommandScheduler(
            watchdog_s=watchdog_s,
            resend_period_s=resend_period_s,
            request_period_s=request_period_s,
        )
        self._reconnects = 0
        self._last_error: str | None = None
        self._tx = Transmitter(
            self._link, self._lock, self._schedule, self._standstill, lambda: self._state.online
        )
        self._rx = NamedThread(target=self._rx_loop, name="kobuki-rx", daemon=True)
        self._rx.start()

    @classmethod
    def from_url(cls, url: str, **kwargs: Any) -> KobukiBase:
        """A driver for a pyserial URL: a device or pty path, ``loop://``, ``spy://...``."""
        from drivers.serial_port import open_port

        return cls(lambda: open_port(url), **kwargs)

    # -- the DriveSink interface -------------------------------------------------------

    def command(self, cmd: DriveCommand) -> None:
        """Command a body velocity (converted as the official driver does); never blocks.

        Ignored once close() has begun: from then on only zero is sent."""
        if not (math.isfinite(cmd.v_mps) and math.isfinite(cmd.omega_radps)):
            logger.warning("non-finite command %r replaced by a stop", cmd)
            base = _STOP
        else:
            base = BaseControl(
                *speed_radius_from_velocity(
                    cmd.v_mps, cmd.omega_radps, wheel_base_m=self._wheel_base_m
                )
            )
        with self._lock:
            ring = not self._closed and self._set_command(base)
        if ring:
            self._tx.ring()

    def stop(self) -> None:
        self.command(DriveCommand(0.0, 0.0))

    def stopped(self) -> bool:
        """True once feedback read after the last stop shows both wheels at rest."""
        with self._lock:
            return self._standstill.confirmed

    def wait_stopped(self, timeout_s: float) -> bool:
        """Block until stopped() (bounded); for shutdown and tests, never the control tick."""
        return wait_until(self.stopped, timeout_s)

    def close(self) -> None:
        """Command zero until feedback shows the wheels at rest (at most stop_confirm_s),
        then stop the threads; the reception thread closes the port. Idempotent."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            ring = self._set_command(_STOP)
            online = self._state.online
        if ring:
            self._tx.ring()
        if online and not self.wait_stopped(self._stop_confirm_s):
            logger.warning("the base did not confirm the stop within %.1f s", self._stop_confirm_s)
        self._closing.set()
        self._tx.stop(timeout_s=2.0)
        self._link.interrupt()  # the reader may be waiting for a silent base
        self._rx.join(timeout=2.0)

    def __enter__(self) -> KobukiBase:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def _set_command(self, base: BaseControl) -> bool:
        """With the lock held: take the command; True if the transmitter must be rung
        (after the lock is released): only a command that must go out now wakes it, an
        unchanged one just refreshes the watchdog."""
        return self._schedule.set_command(base, time.monotonic()) and self._tx.kick()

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

    def silence(self) -> BaseHealth:
        """health() without the counters, cheaply (the loop asks every tick)."""
        now = time.monotonic()
        st = self._state
        with self._lock:
            silence_s = self._clock.silence_s(now)
            online = st.online and silence_s <= self._stream_timeout_s
            return BaseHealth(
                online,
                self._link.connected,
                None if st.last_rx_s is None else silence_s,
                "" if online else "no valid feedback",
            )

    def health(self) -> KobukiHealth:
        now = time.monotonic()
        stats = self._parser.stats()
        st = self._state
        with self._lock:
            silence_s = self._clock.silence_s(now)
            online = st.online and silence_s <= self._stream_timeout_s
            return KobukiHealth(
                online=online,
                connected=self._link.connected,
                reason="" if online else (self._last_error or "no valid feedback"),
                last_feedback_age_s=None if st.last_rx_s is None else silence_s,
                packets_ok=stats.packets,
                packets_dropped=stats.dropped,
                garbage_bytes=stats.garbage_bytes,
                undecodable_subpayloads=st.undecodable,
                reconnects=self._reconnects,
                write_errors=self._link.write_errors,
                write_timeouts=self._link.write_timeouts,
                stopped=self._standstill.confirmed,
                hardware_version=st.hardware_version,
                firmware_version=st.firmware_version,
                udid=st.udid,
                controller_gain=st.controller_gain,
                last_error=self._last_error,
                port_reads=self._link.reads,
                port_writes=self._link.writes,
                transmit_wakes=self._tx.wakes,
                unheard_s=self._clock.unheard_s,
            )

    def wait_online(self, timeout_s: float) -> bool:
        """Block until valid feedback flows (for start-up and tests); False on timeout."""
        return wait_until(lambda: self._state.online, timeout_s)
