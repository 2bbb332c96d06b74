"""Separation from the other robots: the per-tick check and the start's, pure.

A neighbour is another robot's pose as last heard (its ``qbot/<id>/state`` over zenoh:
:mod:`qbotd.telemetry.neighbours` keeps the table). ``[safety] separation_m`` (centre to
centre; 0 disables) is the closest a neighbour may come: nearer, an active run faults
(event ``separation``, then the fault) and a start is refused when the robot's pose or the
table's start pose is within it. A neighbour unheard for ``neighbour_timeout_s`` is
forgotten (event ``neighbour_lost``, once); heard again, it counts again
(``neighbour_seen``).

Ownership: the table is written by zenoh's threads, which only ever swap in a new mapping
(one reference store); :class:`SeparationGuard` is the loop thread's (one owner, no lock)
and reads that reference once per tick. Per tick it walks the few entries (about 3 us
for 8 neighbours) and words nothing unless a neighbour is seen, lost or stops a run.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Protocol

from drivers.hal import Pose2D
from gains import GainTable
from qbotd.config import SafetySection
from qbotd.control.frames import xy_to_world

__all__ = [
    "NO_NEIGHBOURS",
    "Neighbour",
    "NeighbourSource",
    "SeparationGuard",
    "nearest",
    "separation_detail",
]

logger = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class Neighbour:
    """Another robot's position as last heard: ``heard_s`` is our monotonic clock then."""

    robot_id: str
    x_m: float
    y_m: float
    heard_s: float


class NeighbourSource(Protocol):
    """Where the neighbours come from: the newest table, a mapping never changed in place."""

    def snapshot(self) -> Mapping[str, Neighbour]: ...


class _NoNeighbours:
    def snapshot(self) -> Mapping[str, Neighbour]:
        return {}


NO_NEIGHBOURS: NeighbourSource = _NoNeighbours()


def nearest(
    x_m: float, y_m: float, table: Mapping[str, Neighbour], now_s: float, timeout_s: float
) -> tuple[Neighbour, float] | None:
    """The nearest neighbour heard within ``timeout_s`` of ``now_s`` and its distance (m)."""
    best: Neighbour | None = None
    best_m = math.inf
    for n in table.values():
        if now_s - n.heard_s > timeout_s:
            continue
        d_m = math.hypot(n.x_m - x_m, n.y_m - y_m)
        if d_m < best_m:
            best, best_m = n, d_m
    return None if best is None else (best, best_m)


def separation_detail(n: Neighbour, distance_m: float, limit_m: float) -> str:
    """The words of a separation event: who, how near, the limit."""
    return (
        f"{n.robot_id} at {distance_m:.3f} m, closer than separation_m {limit_m:g} m "
        f"(it is at ({n.x_m:.3f}, {n.y_m:.3f}) m)"
    )


class SeparationGuard:
    """The loop thread's view of the neighbours: seen and lost events, the nearest one.

    safety: the limits; emit(kind, detail, stamp_s): the daemon's event output; turn_rad:
    the pose source's frame turn (qbotd.control.frames): the robot's poses are given back in
    the world frame, where the other robots publish theirs. ``source``
    is set once by the service before the loop runs (NO_NEIGHBOURS until then, and with
    ``separation_m = 0``).
    """

    def __init__(
        self, safety: SafetySection, emit: Callable[[str, str, float], None],
        turn_rad: float = 0.0,
    ) -> None:  # fmt: skip
        self._turn_rad = turn_rad
        self._limit_m = safety.separation_m
        self._timeout_s = safety.neighbour_timeout_s
        self._emit = emit
        self.source: NeighbourSource = NO_NEIGHBOURS
        self._known: set[str] = set()  # neighbours heard within the timeout, as last ticked
        self._too_close: tuple[Neighbour, float] | None = None  # this tick's, if any

    def update(self, pose: tuple[float, float, float], now_s: float) -> None:
        """Once per tick: note neighbours seen and lost, and whether one is too close to
        ``pose`` (x_m, y_m, theta_rad; NaN when there is none): the estimate at the moment
        this tick's command acts, so the check leads the robot rather than trails it."""
        self._too_close = None
        if self._limit_m <= 0.0:
            return
        table = self.source.snapshot()  # one reference read: zenoh swaps, never edits
        fresh, changed = 0, False
        for robot_id, n in table.items():
            if now_s - n.heard_s <= self._timeout_s:
                fresh += 1
                changed = changed or robot_id not in self._known
        if changed or fresh != len(self._known):
            self._track(table, now_s)
        if not (math.isfinite(pose[0]) and math.isfinite(pose[1])):
            return
        x_m, y_m = xy_to_world(pose[0], pose[1], self._turn_rad) if self._turn_rad else pose[:2]
        near = nearest(x_m, y_m, table, now_s, self._timeout_s)
        if near is not None and near[1] < self._limit_m:
            self._too_close = near  # worded only if it stops a run (violation)

    def _track(self, table: Mapping[str, Neighbour], now_s: float) -> None:
        fresh = {k for k, n in table.items() if now_s - n.heard_s <= self._timeout_s}
        for robot_id in sorted(fresh - self._known):
            n = table[robot_id]
            self._emit("neighbour_seen", f"{robot_id} at ({n.x_m:.3f}, {n.y_m:.3f}) m", now_s)
        for robot_id in sorted(self._known - fresh):
            last = table.get(robot_id)
            age = f"{now_s - last.heard_s:.2f} s" if last is not None else "a while"
            detail = (
                f"{robot_id}: no state for {age} (neighbour_timeout_s {self._timeout_s:g} s); "
                "forgotten"
            )
            logger.info("neighbour %s", detail)
            self._emit("neighbour_lost", detail, now_s)
        self._known = fresh

    def violation(self, now_s: float) -> str | None:
        """The fault reason when a neighbour is too close at this tick (a ``separation``
        event is emitted with it), else None."""
        if self._too_close is None:
            return None
        detail = separation_detail(*self._too_close, self._limit_m)
        self._emit("separation", detail, now_s)
        return f"separation: {detail}"

    def start_refusal(self, pose: Pose2D | None, table: GainTable, now_s: float) -> str | None:
        """Why a start must not go: the robot's pose or the table's start pose within
        ``separation_m`` of a neighbour (None: it may)."""
        if self._limit_m <= 0.0:
            return None
        neighbours = self.source.snapshot()
        x0, y0 = (float(v) for v in table.nominal_at(0.0)[0][:2])
        places = [("the start pose", *xy_to_world(x0, y0, self._turn_rad))]
        if pose is not None:
            places.insert(0, ("the robot", *xy_to_world(pose.x_m, pose.y_m, self._turn_rad)))
        for what, x_m, y_m in places:
            near = nearest(x_m, y_m, neighbours, now_s, self._timeout_s)
            if near is not None and near[1] < self._limit_m:
                n, d_m = near
                return (
                    f"refused: {what} ({x_m:.3f}, {y_m:.3f}) m is {d_m:.3f} m from {n.robot_id} "
                    f"at ({n.x_m:.3f}, {n.y_m:.3f}) m, closer than [safety] separation_m "
                    f"{self._limit_m:g} m"
                )
        return None
