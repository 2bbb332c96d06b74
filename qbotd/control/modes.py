"""The run modes and which of them move the robot."""

from __future__ import annotations

from enum import StrEnum

__all__ = ["ACTIVE_MODES", "Mode"]


class Mode(StrEnum):
    """idle -> starting (waiting for the base to move) -> running -> finished | stopped | fault."""

    IDLE = "idle"
    STARTING = "starting"
    RUNNING = "running"
    FINISHED = "finished"
    STOPPED = "stopped"
    FAULT = "fault"


ACTIVE_MODES = frozenset({Mode.STARTING, Mode.RUNNING})
