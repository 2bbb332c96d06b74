"""KobukiFirmware: a simulated Kobuki base on a pseudo-terminal, moving a DiffDrivePlant.

It streams 50 Hz feedback in the real sub-payload order, executes the host's commands
(``drivers.kobuki.firmware_commands``: base control with the firmware's semantics, version,
UDID and gain requests answered in the next packet) and takes injected faults.
"""

from __future__ import annotations

import logging
import os
import random
import threading
import time
from dataclasses import replace

from drivers.kobuki.commands import BaseControl, Command, decode_commands
from drivers.kobuki.faults import WireFaults
from drivers.kobuki.feedback import Udid, Version, decode_feedback, encode_feedback
from drivers.kobuki.firmware_commands import (
    DEFAULT_FIRMWARE_VERSION,
    DEFAULT_HARDWARE_VERSION,
    DEFAULT_UDID,
    HostCommands,
    ReceivedCommand,
)
from drivers.kobuki.firmware_gaps import GapLog, PacketGaps
from drivers.kobuki.parser import PacketParser, ParserStats
from drivers.kobuki.protocol import (
    FEEDBACK_PERIOD_S,
    FIRMWARE_WHEEL_BASE_M,
    MAX_WHEEL_SPEED_MPS,
    KobukiFrameError,
    frame,
)
from drivers.kobuki.ptylink import PtyLink
from drivers.kobuki.sensors import SensorState, SensorSynth, with_replies
from drivers.kobuki.standby import MAX_STANDBY_S, FirmwareStandby, NoStandby
from drivers.plant import DiffDrivePlant
from drivers.ticker import SpreadTicker

__all__ = ["KobukiFirmware", "ReceivedCommand"]

logger = logging.getLogger(__name__)

# Behind schedule by more than this, the firmware skips ahead instead of bursting.
_MAX_LAG_S = 0.2


class KobukiFirmware:
    """A simulated Kobuki firmware serving on a pty linked at ``link_path``.

    plant: the robot it moves; step_plant: False when someone else (a world simulator)
    steps the plant, then the firmware only commands and samples it.
    command_latency_s: dead time between reading a command and driving the wheels (the
    real base has about 0.2 s). firmware_watchdog_s: stop if no base control arrives for
    this long (None: latch the last command, as the real firmware does).
    wheel_base_m, max_wheel_speed_mps: the geometry and limit (speed, radius) is decoded with.
    standby_s: a standby process writes the feedback on for at most this long while this
    one is stalled (drivers.kobuki.standby_slot; 0: none, as for an in-process firmware).
    """

    def __init__(  # noqa: PLR0913
        self,
        plant: DiffDrivePlant,
        *,
        link_path: str | os.PathLike[str],
        step_plant: bool = True,
        command_latency_s: float = 0.0,
        firmware_watchdog_s: float | None = None,
        seed: int = 0,
        wheel_base_m: float = FIRMWARE_WHEEL_BASE_M,
        max_wheel_speed_mps: float = MAX_WHEEL_SPEED_MPS,
        period_s: float = FEEDBACK_PERIOD_S,
        hardware_version: Version = DEFAULT_HARDWARE_VERSION,
        firmware_version: Version = DEFAULT_FIRMWARE_VERSION,
        udid: Udid = DEFAULT_UDID,
        battery_v: float = 16.1,
        charger: int = 0,
        standby_s: float = 0.0,
    ) -> None:
        if command_latency_s < 0.0 or not period_s > 0.0:
            raise ValueError("command_latency_s must be >= 0 and period_s > 0")
        if firmware_watchdog_s is not None and not firmware_watchdog_s > 0.0:
            raise ValueError("firmware_watchdog_s must be > 0 or None")
        if not 0.0 <= standby_s <= MAX_STANDBY_S:
            raise ValueError(f"standby_s must be in 0..{MAX_STANDBY_S} s, got {standby_s}")
        self.plant = plant
        self._link = PtyLink(link_path)
        self._step_plant = step_plant
        self._period_s = period_s
        self._host = HostCommands(
            plant, latency_s=command_latency_s, watchdog_s=firmware_watchdog_s,
            wheel_base_m=wheel_base_m, max_wheel_speed_mps=max_wheel_speed_mps,
            versions=(hardware_version, firmware_version, udid), now_s=time.monotonic(),
        )  # fmt: skip
        self._rng = random.Random(seed)
        self._synth = SensorSynth(plant.state(), seed=seed,
                                  plant_wheel_base_m=plant.params.wheel_base_m)  # fmt: skip
        self._sensors = SensorState(battery_v=battery_v, charger=charger)
        self._lock = threading.Lock()
        self._ticker: SpreadTicker | None = None
        self._parser = PacketParser()
        self._faults = WireFaults(self._rng)
        self._silent_until_s = 0.0
        self._deaf_until_s = 0.0
        self._replug_at_s: float | None = None
        self._packets_sent = 0
        self._gaps = GapLog(period_s, over_s=3.0 * period_s)
        self._first_device: str | None = None
        # Owned under self._lock; a process of its own stands in while this one is late.
        self._standby = FirmwareStandby(period_s, standby_s) if standby_s > 0.0 else NoStandby()

    # -- lifecycle -------------------------------------------------------------------

    def start(self) -> str:
        """Create the pty and the link and start serving; returns the pty device path."""
        if self._ticker is not None:
            raise RuntimeError("firmware already started")
        self._first_device = self._link.open()
        self._standby.attach(self._link.open_fd())
        self._ticker = SpreadTicker(
            self._period_s, self._on_tick, name="kobuki-firmware", max_lag_s=_MAX_LAG_S
        )
        self._ticker.start()
        return self._first_device

    def stop(self) -> None:
        """Stop serving, close the pty and remove the link."""
        if self._ticker is not None:
            self._ticker.stop(timeout_s=2.0)
        with self._lock:
            self._standby.close()
            self._link.close()

    def __enter__(self) -> KobukiFirmware:
        self.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self.stop()

    @property
    def device_path(self) -> str | None:
        """The current pty device (None while unplugged)."""
        return self._link.device_path if self._link.is_open else None

    @property
    def timestamp_ms(self) -> int:
        with self._lock:
            return self._synth.timestamp_ms

    @property
    def standby(self) -> FirmwareStandby:
        """The standby pacer's side of this firmware (``sent``, ``pacer_pid``)."""
        return self._standby

    @property
    def packets_sent(self) -> int:
        with self._lock:
            return self._packets_sent

    def packet_gaps(self) -> PacketGaps:
        """The longest gap between two packets written (drivers.kobuki.firmware_gaps)."""
        with self._lock:
            return self._gaps.summary()

    def received(self) -> list[ReceivedCommand]:
        with self._lock:
            return list(self._host.received)

    def active_command(self) -> BaseControl:
        """The base control currently driving the wheels."""
        with self._lock:
            return self._host.active

    def parser_stats(self) -> ParserStats:
        with self._lock:
            return self._parser.stats()

    # -- faults and world events -----------------------------------------------------

    def inject_garbage(self, n_bytes: int) -> None:
        with self._lock:
            self._faults.garbage += max(0, n_bytes)

    def corrupt_checksums(self, n_packets: int) -> None:
        with self._lock:
            self._faults.corrupt += max(0, n_packets)

    def inject_false_headers(self, n_packets: int) -> None:
        """Precede the next packets with ``AA 55`` and a random length (a swallowing header)."""
        with self._lock:
            self._faults.false_headers += max(0, n_packets)

    def inject_inner_headers(self, n_packets: int) -> None:
        """Put ``AA 55`` inside the next packets' payload (the GPI spare word)."""
        with self._lock:
            self._faults.inner_headers += max(0, n_packets)

    def split_writes(self, n_packets: int) -> None:
        """Write the next packets in two parts a few ms apart (partial reads)."""
        with self._lock:
            self._faults.split += max(0, n_packets)

    def silence(self, duration_s: float) -> None:
        with self._lock:
            self._silent_until_s = time.monotonic() + max(0.0, duration_s)

    def deaf(self, duration_s: float) -> None:
        """Stop reading the host for duration_s (a starved device): its writes pile up in
        the pty and, once the buffer is full, time out; feedback keeps flowing."""
        with self._lock:
            self._deaf_until_s = time.monotonic() + max(0.0, duration_s)

    def unplug(self, duration_s: float) -> None:
        """Close the pty and remove the link; re-create both (a new pty) after duration_s."""
        with self._lock:
            self._standby.detach()  # its copy of the pty would keep the line up
            self._link.close()
            self._replug_at_s = time.monotonic() + max(0.0, duration_s)

    def set_sensors(self, **changes: object) -> None:
        """Change SensorState fields: bumper, wheel_drop, cliff, buttons, over_current,
        charger (bit fields as on the wire), battery_v, digital_in."""
        with self._lock:
            self._sensors = replace(self._sensors, **changes)  # type: ignore[arg-type]
            self._host.cut_off(bool(self._sensors.over_current))

    def sensors(self) -> SensorState:
        with self._lock:
            return self._sensors

    # -- the firmware loop -----------------------------------------------------------

    def _on_tick(self, now: float, dt_s: float) -> None:
        """One feedback period, run by whichever ticker thread woke first (see
        drivers/ticker.py: a simulated microcontroller must not stop with one stalled CPU)."""
        try:
            self._tick(now, round(dt_s * 1000.0))
        except OSError as exc:
            logger.warning("firmware tick failed: %s", exc)

    def _tick(self, now: float, dt_ms: int) -> None:
        with self._lock:
            if self._replug_at_s is not None and now >= self._replug_at_s:
                self._replug_at_s = None
                self._parser.reset()
                self._link.open()
                self._standby.attach(self._link.open_fd())
            self._serve_host(now)
            standby = self._standby
            dt_ms = standby.peek_dt_ms(dt_ms)
            state = self.plant.step(dt_ms / 1000.0) if self._step_plant else self.plant.state()
            payload = self._synth.payload(state, self._sensors, dt_ms)
            replies = self._host.take_replies()
            with standby.locked():  # a short hold: the pacer writes only when it is free
                if now < self._silent_until_s or not self._link.is_open:
                    self._gaps.reset()
                    standby.disable()
                    return
                payload = standby.before_write(payload, now, self._gaps, state,
                                               self._synth.rate_cdeg_s)  # fmt: skip
                self._synth.restamp(payload)
                carried = None if replies else payload  # a reply is answered once, never again
                if replies:  # now and then: the full encoder puts them in the firmware's order
                    payload = encode_feedback(with_replies(decode_feedback(payload), **replies))
                chunks = self._faults.chunks(frame(self._faults.payload(payload)))
                if len(chunks) == 1 and standby.overtaken():  # stopped here: the pacer's is newer
                    return
                self._packets_sent += 1
                if len(chunks) == 1:  # timed as issued: a thread stopped at its return wrote
                    written_s = time.monotonic()
                    self._link.write(chunks[0])
                    self._gaps.on_write(now, written_s)
                    # after the write: a pacer standing in between carries on the one before
                    standby.offer(carried, state, self._synth.rate_cdeg_s, self._gaps, written_s)
                    return
                self._gaps.reset()  # a split write is a fault injected on purpose
                standby.disable()
        for i, chunk in enumerate(chunks):
            if i:
                time.sleep(0.003)
            with self._lock:
                self._link.write(chunk)

    def _serve_host(self, now: float) -> None:
        """Read and execute what the host sent; bad bytes are dropped by the parser."""
        try:
            data = b"" if now < self._deaf_until_s else self._link.read_available()
        except OSError as exc:
            logger.debug("host read: %s", exc)
            data = b""
        commands: list[Command] = []
        for payload in self._parser.feed(data) if data else ():
            try:
                commands += decode_commands(payload)
            except KobukiFrameError:
                continue
        self._host.take(commands, now)
