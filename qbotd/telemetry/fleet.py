"""Commands to many robots at once: a common timed start and a concurrent stop, measured.

``start_all`` sends every robot the same start instant (wall clock: the clock robots share
across machines), then reads from each daemon's status (``run_start``) when its run really
began; ``stop_all`` sends the stops back to back (never one after the other's reply) and
takes each stop's instant from its reply (``applied_wall_s``). Each outcome reports the
spread (latest minus earliest) of those instants.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime
from typing import Any, Final

from qbotd.telemetry.client import QbotClient
from qbotd.telemetry.errors import TelemetryError

__all__ = [
    "FleetOutcome",
    "RobotOutcome",
    "default_start_at",
    "parse_start_at",
    "start_all",
    "stop_all",
]

MIN_LEAD_S: Final = 0.5  # the default instant is the next whole second at least this ahead
_POLL_S: Final = 0.05
_ENDED: Final = frozenset({"idle", "stopped", "fault", "finished"})


def default_start_at(now_wall_s: float) -> float:
    """The next whole second at least MIN_LEAD_S ahead of ``now_wall_s``."""
    return float(math.ceil(now_wall_s + MIN_LEAD_S))


def parse_start_at(text: str, now_wall_s: float) -> float:
    """``+S`` (seconds from now) or an ISO 8601 date-time or time of day (today; without an
    offset, local time) as a wall-clock instant; ValueError saying the forms otherwise."""
    text = text.strip()
    forms = "use +S (seconds from now) or an ISO time such as 2026-05-04T10:30:00Z or 10:30:00"
    if text.startswith("+"):
        try:
            seconds = float(text[1:])
        except ValueError:
            raise ValueError(f"{text!r}: {forms}") from None
        if not math.isfinite(seconds) or seconds <= 0.0:
            raise ValueError(f"{text!r}: seconds from now must be positive")
        return now_wall_s + seconds
    try:
        when = datetime.fromisoformat(text)
    except ValueError:
        try:
            today = datetime.fromtimestamp(now_wall_s).date().isoformat()
            when = datetime.fromisoformat(f"{today}T{text}")
        except ValueError:
            raise ValueError(f"{text!r}: {forms}") from None
    return when.timestamp()


@dataclass(frozen=True, slots=True)
class RobotOutcome:
    """One robot's answer. wall_s: a stop's applied instant, or when a start's run began
    (its first tick); t0_wall_s: a start's trajectory time 0; both wall clock, s."""

    robot_id: str
    ok: bool
    error: str | None = None
    mode: str | None = None
    wall_s: float | None = None
    t0_wall_s: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"robot": self.robot_id, "ok": self.ok, "error": self.error, "mode": self.mode,
                "wall_s": self.wall_s, "t0_wall_s": self.t0_wall_s}  # fmt: skip


@dataclass(frozen=True, slots=True)
class FleetOutcome:
    """Every robot's outcome of one verb; at_wall_s: the start instant asked for."""

    verb: str
    robots: tuple[RobotOutcome, ...]
    at_wall_s: float | None = None

    @property
    def ok(self) -> bool:
        return bool(self.robots) and all(r.ok for r in self.robots)

    @property
    def spread_s(self) -> float | None:
        """Latest minus earliest instant of the robots that said when (None: none did)."""
        instants = [r.wall_s for r in self.robots if r.ok and r.wall_s is not None]
        return max(instants) - min(instants) if instants else None

    @property
    def t0_spread_s(self) -> float | None:
        """The same for a start's trajectory time 0."""
        instants = [r.t0_wall_s for r in self.robots if r.ok and r.t0_wall_s is not None]
        return max(instants) - min(instants) if instants else None

    def to_dict(self) -> dict[str, Any]:
        body: dict[str, Any] = {"verb": self.verb, "ok": self.ok,
                                "robots": [r.to_dict() for r in self.robots]}  # fmt: skip
        body[f"{self.verb}_spread_s"] = self.spread_s
        if self.verb == "start":
            body["at_wall_s"] = self.at_wall_s
            body["t0_spread_s"] = self.t0_spread_s
        return body


def stop_all(client: QbotClient, robot_ids: Sequence[str]) -> FleetOutcome:
    """Stop every robot together; each outcome's wall_s is when its loop applied the stop."""
    outcomes = []
    for robot, reply in zip(robot_ids, client.command_many(robot_ids, "stop"), strict=True):
        if isinstance(reply, TelemetryError):
            outcomes.append(RobotOutcome(robot, ok=False, error=str(reply)))
        else:
            outcomes.append(RobotOutcome(robot, reply.ok, reply.error, reply.mode,
                                         wall_s=reply.applied_wall_s))  # fmt: skip
    return FleetOutcome("stop", tuple(outcomes))


def start_all(
    client: QbotClient,
    robot_ids: Sequence[str],
    *,
    at_wall_s: float,
    fields: Mapping[str, object] | None = None,
) -> FleetOutcome:
    """Start every robot at ``at_wall_s``, wait for the instant, and read when each began.

    fields: the start command's other fields (table, x0, check_x0). A robot that accepted
    the start but ended before it began (a fault, a stop), or reports no beginning within
    the client's timeout after the instant, is not ok, with the reason.
    """
    args = {**(fields or {}), "at": at_wall_s}
    replies = client.command_many(robot_ids, "start", args)
    outcomes: dict[str, RobotOutcome] = {}
    for robot, reply in zip(robot_ids, replies, strict=True):
        if isinstance(reply, TelemetryError):
            outcomes[robot] = RobotOutcome(robot, ok=False, error=str(reply))
        else:
            outcomes[robot] = RobotOutcome(robot, reply.ok, reply.error, reply.mode)
    waiting = [r for r in robot_ids if outcomes[r].ok]
    deadline_s = at_wall_s + client.timeout_s
    if waiting:
        time.sleep(max(0.0, at_wall_s - time.time() + _POLL_S))
    while waiting:
        for robot, status in zip(waiting, client.status_many(waiting), strict=True):
            began = {} if isinstance(status, TelemetryError) else status.get("run_start") or {}
            mode = status_mode(status)
            if began.get("at_wall_s") == at_wall_s:  # this start's run, not an earlier one
                outcomes[robot] = RobotOutcome(robot, True, None, mode,
                                               began.get("started_wall_s"),
                                               began.get("t0_wall_s"))  # fmt: skip
            elif mode in _ENDED and isinstance(status, dict):
                why = f"{mode} before its start instant: {status.get('reason')}"
                outcomes[robot] = RobotOutcome(robot, False, why, mode)
        waiting = [r for r in waiting if outcomes[r].ok and outcomes[r].wall_s is None]
        if not waiting or time.time() >= deadline_s:
            break
        time.sleep(_POLL_S)
    for robot in waiting:
        why = f"accepted, but reported no start within {client.timeout_s:g} s of the instant"
        outcomes[robot] = RobotOutcome(robot, False, why, outcomes[robot].mode)
    return FleetOutcome("start", tuple(outcomes[r] for r in robot_ids), at_wall_s)


def status_mode(status: Mapping[str, Any] | TelemetryError) -> str | None:
    """The mode in a status map (None for an error)."""
    mode = None if isinstance(status, TelemetryError) else status.get("mode")
    return mode if isinstance(mode, str) else None
