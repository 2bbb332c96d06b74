"""The fleet run judged on the world's truth: one summary per robot and the fleet's figures.

Each robot is judged as the single robot is (qbotd.sim.world_truth): its true track,
turned into its own frame (its ``frame_rotation_rad``, as its daemon sees the world), from
its ``running`` event to its end event, against its table's nominal. The fleet figures:
the worst truth settle time (None if a robot never settled), the minimum centre-to-centre
distance between any two robots over the fleet's run (from the first start to the last
end, every track put on the first's stamps), the spread of the start instants, the
robots that faulted, and the overruns. A run's start instant is its trajectory time 0:
its ``running`` event's stamp less the event's trajectory time (0 for a start at the
command; a timed start's first tick comes a little after its instant, which is t = 0).
Every process stamps with the same monotonic clock.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from gains import GainTable
from qbotd.control.modes import Mode
from qbotd.runtime.records import Event
from qbotd.sim.fleet_formation import RobotPlan
from qbotd.sim.truth import NO_TRUTH
from qbotd.sim.world_truth import run_window, sim_truth

__all__ = [
    "FleetFigures", "at_origin", "fleet_figures", "min_separation_m", "robot_truth", "turn_track",
]  # fmt: skip

_END_KINDS = (Mode.FINISHED.value, Mode.STOPPED.value, Mode.FAULT.value)


@dataclass(frozen=True)
class FleetFigures:
    """The fleet's summary (``{"fleet": ...}``); times in s, distances in m."""

    robots: int
    finished: int
    worst_settle_time_s: float | None
    min_separation_m: float | None
    start_spread_s: float | None
    faults: list[dict[str, str]]
    overruns: int

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready values."""
        return asdict(self)


def turn_track(track: np.ndarray, angle_rad: float) -> np.ndarray:
    """Rows (stamp, x, y, theta) turned about the origin by ``angle_rad``."""
    if angle_rad == 0.0 or len(track) == 0:
        return track
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    out = track.copy()
    out[:, 1] = c * track[:, 1] - s * track[:, 2]
    out[:, 2] = s * track[:, 1] + c * track[:, 2]
    out[:, 3] = track[:, 3] + angle_rad
    return out


def robot_truth(
    plan: RobotPlan, table: GainTable, track: np.ndarray, events: Sequence[Event],
    duration_s: float,
) -> dict[str, Any]:  # fmt: skip
    """The truth figures of one robot's run (NO_TRUTH's keys when it did not run)."""
    window = run_window(at_origin(events), min(table.duration, duration_s or table.duration))
    if window is None or len(track) < 2:
        return NO_TRUTH.to_dict()
    own = turn_track(track, plan.frame_rotation_rad)
    empty = np.empty((0, 3))
    truth = sim_truth(own, table, window, configured_latency_s=0.0, pickups=empty, ticks=empty)
    return truth.to_dict()


def min_separation_m(tracks: Sequence[np.ndarray], start_s: float, end_s: float) -> float | None:
    """The smallest distance between any two tracks' positions within [start_s, end_s]."""
    if len(tracks) < 2 or any(len(t) < 2 for t in tracks):
        return None
    ref = tracks[0]
    stamps = ref[(ref[:, 0] >= start_s) & (ref[:, 0] <= end_s), 0]
    if len(stamps) == 0:
        return None
    xy = [np.stack([np.interp(stamps, t[:, 0], t[:, 1]), np.interp(stamps, t[:, 0], t[:, 2])],
                   axis=1) for t in tracks]  # fmt: skip
    best = math.inf
    for i in range(len(xy)):
        for j in range(i + 1, len(xy)):
            best = min(best, float(np.min(np.hypot(*(xy[i] - xy[j]).T))))
    return best


def fleet_figures(
    robots: Sequence[dict[str, Any]],
    events: Sequence[Sequence[Event]],
    tracks: Sequence[np.ndarray],
) -> FleetFigures:
    """The fleet's figures from each robot's summary, events and true (lab-frame) track."""
    starts = [_last(at_origin(evs), (Mode.RUNNING.value,)) for evs in events]
    ends = [_last(evs, _END_KINDS) for evs in events]
    began = [s.stamp_s for s in starts if s is not None]
    ended = [e.stamp_s for e in ends if e is not None]
    settles: list[float | None] = [r.get("truth_settle_time_s") for r in robots]
    known = [s for s in settles if s is not None]
    separation = None
    if began:
        separation = min_separation_m(tracks, min(began), max(ended) if ended else math.inf)
    faults = [
        {"robot_id": str(r["robot_id"]), "reason": str(r.get("reason") or r.get("mode"))}
        for r in robots
        if r.get("mode") != Mode.FINISHED.value
    ]
    return FleetFigures(
        robots=len(robots),
        finished=sum(r.get("mode") == Mode.FINISHED.value for r in robots),
        worst_settle_time_s=max(known) if known and len(known) == len(settles) else None,
        min_separation_m=separation,
        start_spread_s=(max(began) - min(began)) if len(began) == len(robots) else None,
        faults=faults,
        overruns=sum(int(r.get("overruns") or 0) for r in robots),
    )


def at_origin(events: Sequence[Event]) -> list[Event]:
    """``events`` with each ``running`` event moved to its run's trajectory time 0."""
    return [
        Event(e.kind, e.stamp_s - e.t_s, e.detail, 0.0) if e.kind == Mode.RUNNING.value else e
        for e in events
    ]


def _last(events: Sequence[Event], kinds: tuple[str, ...]) -> Event | None:
    return next((e for e in reversed(events) if e.kind in kinds), None)
