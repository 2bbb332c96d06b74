"""``qbotd sim`` judged on the world's truth: the world simulator's true track and command
pickups (drivers.sim.tracklog) beside the daemon's ticks, after the run.

Both processes stamp with ``time.monotonic()``. The run's trajectory time 0 is its
``running`` event; it ends at its end event (or its duration, whichever is first).

The link's own actuation latency is measured, not assumed: the firmware reads the pty
once per feedback period F (20 ms) and the last command read wins, so a command waits
d = (pickup time - the last tick before it) for its pickup, and the wheels then hold it
for F where the daemon's record holds each command for one tick period P. Against the
recorded commands (each held from its tick's stamp, as a calibration takes them) the
plant's input is late by mean(d) + (F - P) / 2: the link's own latency. F and P are
the median spacings of the pickups and the ticks; the mean of d is over the run.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from gains import GainTable
from qbotd.modes import Mode
from qbotd.records import Event, TickRecord
from qbotd.truth import TruthSummary, truth_summary

__all__ = ["RunWindow", "TickStamps", "link_latency_s", "read_floats", "run_window", "sim_truth"]

_END_KINDS = (Mode.FINISHED.value, Mode.STOPPED.value, Mode.FAULT.value)


class TickStamps:
    """An output keeping the last ``capacity`` tick stamps (a ring; no allocation per tick).

    One owner: the loop thread writes (record_tick); :meth:`stamps` is read after the
    loop has ended (Service.run returned).
    """

    def __init__(self, capacity: int) -> None:
        self._stamps = np.full(max(2, capacity), np.nan)
        self._n = 0

    def record_tick(self, rec: TickRecord) -> None:
        """Keep the tick's stamp."""
        self._stamps[self._n % len(self._stamps)] = rec.stamp_s
        self._n += 1

    def record_event(self, ev: Event) -> None:
        """Events are not kept here."""

    def stamps(self) -> np.ndarray:
        """The kept stamps, oldest first."""
        k = len(self._stamps)
        if self._n <= k:
            return self._stamps[: self._n].copy()
        i = self._n % k
        return np.concatenate([self._stamps[i:], self._stamps[:i]])


@dataclasses.dataclass(frozen=True)
class RunWindow:
    """A run's monotonic start (trajectory time 0) and end, and whether it finished."""

    start_s: float
    end_s: float
    finished: bool


def run_window(events: Sequence[Event], duration_s: float) -> RunWindow | None:
    """The last run in ``events`` (None if none ran): from its ``running`` event to its
    end event or ``duration_s`` later, whichever is first."""
    starts = [i for i, e in enumerate(events) if e.kind == Mode.RUNNING.value]
    if not starts:
        return None
    start = events[starts[-1]]
    end = next((e for e in events[starts[-1] + 1 :] if e.kind in _END_KINDS), None)
    end_s = start.stamp_s + duration_s if end is None else end.stamp_s
    finished = end is not None and end.kind == Mode.FINISHED.value
    return RunWindow(start.stamp_s, min(end_s, start.stamp_s + duration_s), finished)


def read_floats(path: Path, columns: int) -> np.ndarray:
    """A world log (raw little-endian float64) as rows of ``columns``; empty if missing."""
    try:
        data = np.fromfile(path, dtype="<f8")
    except (OSError, ValueError):
        data = np.empty(0)
    rows = len(data) // columns
    return data[: rows * columns].reshape(rows, columns)


def link_latency_s(pickups_s: np.ndarray, ticks_s: np.ndarray, window: RunWindow) -> float | None:
    """The link's own actuation latency over ``window`` (see the module docstring)."""
    ticks = np.sort(ticks_s[np.isfinite(ticks_s)])
    inside = pickups_s[(pickups_s >= window.start_s) & (pickups_s <= window.end_s)]
    if len(ticks) < 2 or len(inside) < 2:
        return None
    last = np.searchsorted(ticks, inside, side="right") - 1
    ok = last >= 0
    if not ok.any():
        return None
    wait_s = inside[ok] - ticks[last[ok]]
    pickup_period_s = float(np.median(np.diff(inside)))
    tick_period_s = float(np.median(np.diff(ticks)))
    return float(np.mean(wait_s)) + 0.5 * (pickup_period_s - tick_period_s)


def sim_truth(
    track: np.ndarray,
    table: GainTable,
    window: RunWindow,
    *,
    configured_latency_s: float,
    pickups_s: np.ndarray,
    ticks_s: np.ndarray,
) -> TruthSummary:
    """The truth figures of the run in ``window`` from the world's ``track`` (N, 4: stamp,
    x, y, theta) against ``table``'s nominal, with the effective actuation latency."""
    rows = track[(track[:, 0] >= window.start_s) & (track[:, 0] <= window.end_s)]
    t_s = np.minimum(rows[:, 0] - window.start_s, table.duration)
    profile = table.reference.profile(t_s)
    nominal = np.stack([profile.x_m, profile.y_m, profile.theta_rad], axis=1)
    truth = truth_summary(t_s, rows[:, 1:], nominal, finished=window.finished)
    link_s = link_latency_s(pickups_s, ticks_s, window)
    effective = None if link_s is None else configured_latency_s + link_s
    return dataclasses.replace(truth, effective_actuation_latency_s=effective)
