"""Zenoh key expressions of one robot: ``qbot/<id>/{state,event,status,alive,cmd/<verb>}``."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Final

from qbotd.telemetry.errors import TelemetryConfigError

__all__ = ["ALL_ALIVE", "DEFAULT_ROBOT_ID", "ROOT", "RobotKeys", "robot_id_from_key"]

ROOT: Final = "qbot"
DEFAULT_ROBOT_ID: Final = "qbot"
ALL_ALIVE: Final = f"{ROOT}/*/alive"
# One key chunk: no wildcards, no '/', no '@' prefix (verbatim chunks escape ACL wildcards).
_ROBOT_ID: Final = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")


@dataclass(frozen=True, slots=True)
class RobotKeys:
    """The key expressions of robot ``robot_id``; the constructor validates the id."""

    robot_id: str = DEFAULT_ROBOT_ID

    def __post_init__(self) -> None:
        if not isinstance(self.robot_id, str) or not _ROBOT_ID.fullmatch(self.robot_id):
            raise TelemetryConfigError(
                f"robot id {self.robot_id!r} must be 1-64 characters of letters, digits, '_', "
                "'.', '-' and start with a letter or digit"
            )

    @property
    def base(self) -> str:
        return f"{ROOT}/{self.robot_id}"

    @property
    def state(self) -> str:
        return f"{self.base}/state"

    @property
    def event(self) -> str:
        return f"{self.base}/event"

    @property
    def status(self) -> str:
        return f"{self.base}/status"

    @property
    def alive(self) -> str:
        return f"{self.base}/alive"

    @property
    def cmd_prefix(self) -> str:
        return f"{self.base}/cmd"

    @property
    def cmd_all(self) -> str:
        return f"{self.cmd_prefix}/**"

    def cmd(self, verb: str) -> str:
        return f"{self.cmd_prefix}/{verb}"


def robot_id_from_key(key: str) -> str | None:
    """The robot id in a key such as ``qbot/<id>/alive``, or None when the key is not ours."""
    parts = key.split("/")
    if len(parts) >= 3 and parts[0] == ROOT and _ROBOT_ID.fullmatch(parts[1]):
        return parts[1]
    return None
