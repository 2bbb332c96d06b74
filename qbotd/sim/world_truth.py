"""``qbotd sim`` judged on the world's truth: the world simulator's true track and command
pickups (drivers.sim.tracklog) beside the daemon's ticks, after the run.

Both processes stamp with ``time.monotonic()``. The run's trajectory time 0 is its
``running`` event; it ends at its end event (or its duration, whichever is first).

The link's own actuation latency is measured, not assumed: the firmware reads the pty
once per feedback period F (20 ms) and the last command read wins, so the command it
takes waited d = (pickup time - the stamp of the tick that sent it) for its pickup, and
the wheels then hold it for F where the daemon's record holds each command for one tick
period P. Against the recorded commands (each held from its tick's stamp, as a
calibration takes them) the plant's input is late by mean(d) + (F - P) / 2: the link's
own latency. The tick that sent a pickup is found by its command (the tick's (v, omega)
in the pickup file's units, ``drivers.sim.tracklog.as_picked_up``), among the last few ticks
before the pickup: the newest tick may not be written yet when the firmware reads. Only
pickups whose command differs from the tick before count (an unchanged command says
nothing of its delay), unless none does. F and P are the median spacings of the pickups
and the ticks.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from drivers.sim.tracklog import as_picked_up
from gains import GainTable
from qbotd.control.modes import Mode
from qbotd.runtime.records import Event, TickRecord
from qbotd.sim.truth import TruthSummary, truth_summary

__all__ = [
    "RunWindow", "TickLog", "sent_commands", "link_latency_s", "read_floats", "run_window",
    "sim_truth",
]  # fmt: skip

_END_KINDS = (Mode.FINISHED.value, Mode.STOPPED.value, Mode.FAULT.value)
_LOOK_BACK = 4  # ticks before a pickup searched for the command it took


class TickLog:
    """An output keeping the last ``capacity`` ticks' (stamp_s, v_mps, omega_radps) in a
    preallocated ring (no allocation per tick).

    One owner: the loop thread writes (record_tick); :meth:`rows` is read after the loop
    has ended (Service.run returned).
    """

    def __init__(self, capacity: int) -> None:
        self._rows = np.full((max(2, capacity), 3), np.nan)
        self._n = 0

    def record_tick(self, rec: TickRecord) -> None:
        """Keep the tick's stamp and command."""
        row = self._rows[self._n % len(self._rows)]
        row[0] = rec.stamp_s
        row[1], row[2] = rec.u
        self._n += 1

    def record_event(self, ev: Event) -> None:
        """Events are not kept here."""

    def rows(self) -> np.ndarray:
        """The kept ticks, oldest first."""
        k = len(self._rows)
        if self._n <= k:
            return self._rows[: self._n].copy()
        i = self._n % k
        return np.concatenate([self._rows[i:], self._rows[:i]])


def sent_commands(ticks: np.ndarray) -> np.ndarray:
    """The ticks' (v, omega) as the world's base receives them: the pickup file's units."""
    pairs = as_picked_up(ticks[:, 1:3].tolist())
    return np.array(pairs, dtype=float).reshape(len(pairs), 2)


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


def link_latency_s(pickups: np.ndarray, ticks: np.ndarray, window: RunWindow) -> float | None:
    """The link's own actuation latency over ``window`` from the firmware's ``pickups``
    (N, 3: stamp, speed, radius) and the daemon's ``ticks`` (M, 3: stamp, v, omega); see
    the module docstring. None if no pickup in the window matches a tick."""
    ticks = ticks[np.isfinite(ticks).all(axis=1)]
    ticks = ticks[np.argsort(ticks[:, 0], kind="stable")]
    inside = pickups[(pickups[:, 0] >= window.start_s) & (pickups[:, 0] <= window.end_s)]
    if len(ticks) < 2 or len(inside) < 2:
        return None
    sent = sent_commands(ticks)
    newest = np.searchsorted(ticks[:, 0], inside[:, 0], side="right") - 1
    waits: list[float] = []
    informative: list[float] = []
    for (stamp_s, speed, radius), k in zip(inside.tolist(), newest.tolist(), strict=True):
        for j in range(k, max(-1, k - _LOOK_BACK), -1):
            if sent[j, 0] == speed and sent[j, 1] == radius:
                waits.append(stamp_s - float(ticks[j, 0]))
                if j > 0 and (sent[j] != sent[j - 1]).any():
                    informative.append(waits[-1])
                break
    if not waits:
        return None
    pickup_period_s = float(np.median(np.diff(inside[:, 0])))
    tick_period_s = float(np.median(np.diff(ticks[:, 0])))
    return float(np.mean(informative or waits)) + 0.5 * (pickup_period_s - tick_period_s)


def sim_truth(
    track: np.ndarray,
    table: GainTable,
    window: RunWindow,
    *,
    configured_latency_s: float,
    pickups: np.ndarray,
    ticks: np.ndarray,
) -> TruthSummary:
    """The truth figures of the run in ``window`` from the world's ``track`` (N, 4: stamp,
    x, y, theta) against ``table``'s nominal, with the effective actuation latency from
    the world's ``pickups`` and the daemon's ``ticks`` (see :func:`link_latency_s`)."""
    rows = track[(track[:, 0] >= window.start_s) & (track[:, 0] <= window.end_s)]
    t_s = np.minimum(rows[:, 0] - window.start_s, table.duration)
    profile = table.reference.profile(t_s)
    nominal = np.stack([profile.x_m, profile.y_m, profile.theta_rad], axis=1)
    truth = truth_summary(t_s, rows[:, 1:], nominal, finished=window.finished)
    link_s = link_latency_s(pickups, ticks, window)
    effective = None if link_s is None else configured_latency_s + link_s
    return dataclasses.replace(truth, effective_actuation_latency_s=effective)
