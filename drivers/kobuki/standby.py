"""The standby pacer: a small process that keeps a stalled simulated firmware's feedback
flowing, for at most a bounded time (``drivers.kobuki.standby_slot`` says why and how).

``StandbyPacer.start`` runs ``python -m drivers.kobuki.pacer`` with the slot and the pty's
master end passed as open file descriptors. The firmware stops it before an unplug
closes the pty (a client must see the hang-up) and starts a new one on the new pty.
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import time
from contextlib import AbstractContextManager, nullcontext
from typing import Final

from drivers.kobuki.firmware_gaps import GapLog
from drivers.kobuki.protocol import TICKS_PER_METRE
from drivers.kobuki.standby_slot import MAX_STANDBY, StandbySlot, after_timestamp, carried_on
from drivers.plant import PlantState

__all__ = ["MAX_STANDBY_S", "FirmwareStandby", "NoStandby", "StandbyPacer"]

logger = logging.getLogger(__name__)

_STOP_WAIT_S: Final = 2.0
MAX_STANDBY_S: Final = 0.6  # a stand-in, not a second firmware: 4x the stalls seen


class StandbyPacer:
    """The firmware's handle on one pacer process (owned by the firmware, under its lock)."""

    def __init__(self, proc: subprocess.Popen[bytes]) -> None:
        self._proc = proc

    @classmethod
    def start(cls, slot: StandbySlot, pty_fd: int, period_s: float) -> StandbyPacer:
        argv = [sys.executable, "-m", "drivers.kobuki.pacer", "--slot-fd", str(slot.fd),
                "--pty-fd", str(pty_fd), "--period", repr(period_s),
                "--parent", str(os.getpid())]  # fmt: skip
        proc = subprocess.Popen(argv, pass_fds=(slot.fd, pty_fd), stdin=subprocess.DEVNULL)
        return cls(proc)

    @property
    def pid(self) -> int:
        return self._proc.pid

    def stop(self) -> None:
        """Kill the process and wait for it (its copy of the pty closes with it)."""
        if self._proc.poll() is None:
            self._proc.kill()
        try:
            self._proc.wait(timeout=_STOP_WAIT_S)
        except subprocess.TimeoutExpired:  # pragma: no cover - SIGKILL does not wait
            logger.warning("standby pacer %d did not exit", self._proc.pid)


class FirmwareStandby:
    """What the firmware holds: the slot and the pacer on its current pty (None while the
    link is down). Used by the firmware's ticking thread and fault methods, under the
    firmware's lock; ``cover_s`` is how long the pacer may stand in for it at most."""

    def __init__(self, period_s: float, cover_s: float, grace_s: float | None = None) -> None:
        self.period_s = period_s
        self.slot = StandbySlot.create(period_s, min(cover_s, MAX_STANDBY * period_s),
                                       0.5 * period_s if grace_s is None else grace_s)  # fmt: skip
        self._pacer: StandbyPacer | None = None
        self._sent_at_close: int | None = None
        self._stolen_at_close = 0
        self._seen = 0  # the pacer's packets at the tick's start (the ticking thread's)
        self._stolen = 0  # the pacer's lockless sends as before_write saw them (the same)
        self.dropped = 0  # the firmware's packets dropped as older than the pacer's (the same)

    def attach(self, pty_fd: int) -> None:
        """A new pty is open: a pacer for it (the old one, if any, is stopped first)."""
        self.detach()
        with self.slot.locked():
            self.slot.disable()  # nothing from the old pty is carried onto the new one
            self.slot.set_ready(False)
        self._pacer = StandbyPacer.start(self.slot, pty_fd, self.period_s)

    def detach(self) -> None:
        """The pty is about to close: the pacer goes first, with its copy of the pty."""
        pacer, self._pacer = self._pacer, None
        if pacer is not None:
            pacer.stop()

    def locked(self) -> AbstractContextManager[None]:
        """The slot, held while the firmware builds and writes a packet."""
        return self.slot.locked()

    def disable(self) -> None:
        """Under ``locked()``: the latest packet is not to be carried on."""
        self.slot.disable()

    def peek_dt_ms(self, dt_ms: int) -> int:
        """As the firmware's tick begins (not under ``locked()``): ``dt_ms``, its time since
        its previous packet, or if the pacer stood in meanwhile, the time really passed."""
        if not self.slot.sent_bare:  # the usual tick: the pacer did not stand in
            self._seen = 0
            return dt_ms
        with self.slot.locked():
            base_s, taken = self.slot.taken()
        self._seen = len(taken)
        if not taken:
            return dt_ms
        return max(dt_ms, round((time.monotonic() - base_s) * 1000.0))

    def before_write(self, payload: bytes, now_s: float, gaps: GapLog, state: PlantState,
                     rate_cdeg_s: float) -> bytes:  # fmt: skip
        """Under ``locked()``, the firmware's packet of the tick that began at ``now_s`` about
        to go out: the pacer's packets since the previous one go into the gap log, and if
        the pacer wrote after the tick began (the firmware stalled inside it), the packet
        is carried on to just after the pacer's latest, so that none goes back in time."""
        self._stolen = self.slot.stolen_bare
        _, taken = self.slot.taken()
        if not taken:
            return payload
        for sent_s in taken:
            gaps.on_write(sent_s, sent_s)
        if len(taken) > self._seen and taken[-1] >= now_s:  # it stalled inside the tick
            payload = carried_on(payload, taken[-1] - now_s + 0.001,
                                 left_tps=state.left_mps * TICKS_PER_METRE,
                                 right_tps=state.right_mps * TICKS_PER_METRE,
                                 rate_cdeg_s=rate_cdeg_s)  # fmt: skip
        # the clocks of both are rounded to the millisecond: never equal, never back
        return after_timestamp(payload, self.slot.pacer_timestamp_ms() + 1)

    def overtaken(self) -> bool:
        """Under ``locked()``, just before the write: whether the pacer sent without the lock
        since ``before_write`` (this thread stopped in its hold), so that the packet about
        to go out is older than the pacer's and must be dropped (counted in ``dropped``)."""
        if self.slot.stolen_bare == self._stolen:
            return False
        self.dropped += 1
        return True

    @property
    def stolen(self) -> int:
        """Packets the pacer sent past a stopped holder of the slot (read bare)."""
        return self.slot.stolen_bare if self._sent_at_close is None else self._stolen_at_close

    def offer(self, payload: bytes | None, state: PlantState, rate_cdeg_s: float,
              gaps: GapLog | None = None, written_s: float = 0.0) -> None:  # fmt: skip
        """Under ``slot.locked()``, just after the firmware wrote ``payload`` at ``written_s``
        (None: a packet that must not be carried on): the pacer's starting point. Unless the
        pacer stood in after the write (this thread stopped there): then its packets since
        go into ``gaps`` and the slot stays as the pacer left it, so that the next tick goes
        after them (a publish now would carry on from a packet older than theirs)."""
        if self.slot.stolen_bare != self._stolen:
            if gaps is not None:
                for sent_s in self.slot.taken()[1]:
                    if sent_s > written_s:
                        gaps.on_write(sent_s, sent_s)
            return
        if payload is None:
            self.slot.disable()
            return
        self.slot.publish(time.monotonic(), payload, state.left_mps * TICKS_PER_METRE,
                          state.right_mps * TICKS_PER_METRE, rate_cdeg_s)  # fmt: skip

    @property
    def pacer_pid(self) -> int | None:
        """The pacer's process while a pty is open."""
        return None if self._pacer is None else self._pacer.pid

    @property
    def ready(self) -> bool:
        """Whether the current pacer has started serving (Python takes ~0.1 s to start)."""
        return self._sent_at_close is None and self._pacer is not None and self.slot.ready

    @property
    def sent(self) -> int:
        """Packets the pacer wrote in all (read bare; kept after close)."""
        closed = self._sent_at_close
        return self.slot.total_sent if closed is None else closed

    def close(self) -> None:
        if self._sent_at_close is None:
            self.detach()
            self._sent_at_close = self.slot.total_sent
            self._stolen_at_close = self.slot.stolen_bare
            self.slot.close()


class NoStandby(FirmwareStandby):
    """A firmware without a pacer: the same calls, doing nothing."""

    def __init__(self) -> None:  # noqa: D107 - no slot, no process
        self.period_s = 0.0
        self.dropped = 0

    def attach(self, pty_fd: int) -> None:
        pass

    def detach(self) -> None:
        pass

    def locked(self) -> AbstractContextManager[None]:
        return nullcontext()

    def disable(self) -> None:
        pass

    def peek_dt_ms(self, dt_ms: int) -> int:
        return dt_ms

    def before_write(self, payload: bytes, now_s: float, gaps: GapLog, state: PlantState,
                     rate_cdeg_s: float) -> bytes:  # fmt: skip
        return payload

    def overtaken(self) -> bool:
        return False

    @property
    def stolen(self) -> int:
        return 0

    def offer(self, payload: bytes | None, state: PlantState, rate_cdeg_s: float,
              gaps: GapLog | None = None, written_s: float = 0.0) -> None:  # fmt: skip
        pass

    @property
    def pacer_pid(self) -> int | None:
        return None

    @property
    def ready(self) -> bool:
        return False

    @property
    def sent(self) -> int:
        return 0

    def close(self) -> None:
        pass
