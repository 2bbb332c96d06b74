"""Commands over ``qbot/<id>/cmd/<verb>``: typed values, strict validation, the handler seam.

Every payload is parsed here before the daemon sees it; a payload that fails any check raises
CommandError naming the problem, and the handler is never called.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from enum import StrEnum
from typing import Any, Final, Protocol

import msgpack

from qbotd.telemetry.errors import CommandError

__all__ = [
    "AsyncCommandHandler",
    "Command",
    "CommandHandler",
    "CommandReply",
    "LoadCommand",
    "Respond",
    "StartCommand",
    "StopCommand",
    "Verb",
    "decode_reply",
    "encode_reply",
    "parse_command",
]

MAX_PAYLOAD_BYTES: Final = 4096
MAX_PATH_CHARS: Final = 1024


class Verb(StrEnum):
    """The command verbs, i.e. the last chunk of ``qbot/<id>/cmd/<verb>``."""

    START = "start"
    STOP = "stop"
    LOAD = "load"


@dataclass(frozen=True, slots=True)
class StartCommand:
    """Start a run. table: gain table to load first (None: the loaded one);
    x0: the initial pose (x_m, y_m, theta_rad) the operator expects; check_x0: whether the
    daemon must refuse to start when the measured pose is outside the safe start region;
    at_wall_s: the instant (wall clock, seconds since the epoch) at which trajectory time 0
    begins (None: at once, the old form), so robots started with one instant run together."""

    table: str | None = None
    x0: tuple[float, float, float] | None = None
    check_x0: bool = True
    at_wall_s: float | None = None


@dataclass(frozen=True, slots=True)
class StopCommand:
    """Stop the run now (the base is commanded to zero)."""


@dataclass(frozen=True, slots=True)
class LoadCommand:
    """Load the gain table at ``table`` (a path on the robot) for the next run."""

    table: str


Command = StartCommand | StopCommand | LoadCommand


@dataclass(frozen=True, slots=True)
class CommandReply:
    """The answer to a command: ok, or refused/failed with ``error`` saying why.

    mode: the daemon's mode after the command; detail: an optional human sentence;
    applied_wall_s: when the daemon's loop applied it (wall clock, seconds since the epoch;
    None: not said), which compares stops and starts across robots.
    """

    ok: bool
    error: str | None = None
    mode: str | None = None
    detail: str | None = None
    applied_wall_s: float | None = None

    @classmethod
    def refused(cls, reason: str, *, mode: str | None = None) -> CommandReply:
        return cls(ok=False, error=reason, mode=mode)


class CommandHandler(Protocol):
    """A synchronous handler (tools, tests): called with validated commands only, one
    at a time, on the zenoh thread that received the query, so it must answer quickly."""

    def handle(self, command: Command) -> CommandReply: ...


Respond = Callable[[CommandReply], None]


class AsyncCommandHandler(Protocol):
    """The daemon's handler: ``accept`` must return at once (it runs on a zenoh thread) and
    call ``respond`` exactly once, from any thread, when the command is done or cancelled."""

    def accept(self, command: Command, respond: Respond) -> None: ...


_FIELDS: Final[Mapping[Verb, frozenset[str]]] = {
    Verb.START: frozenset({"table", "x0", "check_x0", "at"}),
    Verb.STOP: frozenset(),
    Verb.LOAD: frozenset({"table"}),
}
_REQUIRED: Final[Mapping[Verb, frozenset[str]]] = {
    Verb.START: frozenset(),
    Verb.STOP: frozenset(),
    Verb.LOAD: frozenset({"table"}),
}


def _verb(text: str) -> Verb:
    try:
        return Verb(text)
    except ValueError:
        known = ", ".join(sorted(v.value for v in Verb))
        raise CommandError(f"unknown verb {text[:40]!r} (known: {known})") from None


def _args(verb: Verb, payload: bytes) -> dict[str, Any]:
    if len(payload) > MAX_PAYLOAD_BYTES:
        raise CommandError(f"payload of {len(payload)} bytes exceeds {MAX_PAYLOAD_BYTES}")
    if not payload:
        value: object = {}
    else:
        try:
            value = msgpack.unpackb(payload, raw=False, use_list=True, strict_map_key=False)
        except (ValueError, TypeError, msgpack.UnpackException) as exc:
            raise CommandError(f"payload is not valid msgpack: {str(exc)[:80]}") from None
    if not isinstance(value, dict):
        raise CommandError(f"payload must be a msgpack map, got {type(value).__name__}")
    if not all(isinstance(k, str) for k in value):
        raise CommandError("payload field names must be strings")
    extra = sorted(set(value) - _FIELDS[verb])
    if extra:
        allowed = ", ".join(sorted(_FIELDS[verb])) or "none"
        shown = ", ".join(repr(k[:40]) for k in extra[:5])
        raise CommandError(f"unknown field(s) for {verb.value!r}: {shown} (allowed: {allowed})")
    missing = sorted(_REQUIRED[verb] - set(value))
    if missing:
        raise CommandError(f"missing field {missing[0]!r} for {verb.value!r}")
    return value


def _path(value: object, name: str) -> str:
    if not isinstance(value, str):
        raise CommandError(f"field {name!r} must be a string path, got {type(value).__name__}")
    if not value or len(value) > MAX_PATH_CHARS or "\x00" in value:
        raise CommandError(f"field {name!r} must be a non-empty path under {MAX_PATH_CHARS} chars")
    return value


def _bool(value: object, name: str) -> bool:
    if not isinstance(value, bool):
        raise CommandError(f"field {name!r} must be a bool, got {type(value).__name__}")
    return value


def _pose(value: object, name: str) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise CommandError(f"field {name!r} must be a list [x_m, y_m, theta_rad]")
    out: list[float] = []
    for item in value:
        if not isinstance(item, int | float) or isinstance(item, bool):
            raise CommandError(f"field {name!r} must hold numbers, got {type(item).__name__}")
        number = float(item)
        if not math.isfinite(number):
            raise CommandError(f"field {name!r} must hold finite numbers")
        out.append(number)
    return (out[0], out[1], out[2])


def _instant(value: object, name: str) -> float:
    if not isinstance(value, int | float) or isinstance(value, bool):
        raise CommandError(f"field {name!r} must be a number (wall clock s since the epoch)")
    number = float(value)
    if not math.isfinite(number) or number <= 0.0:
        raise CommandError(f"field {name!r} must be a finite, positive wall-clock time")
    return number


def parse_command(verb: str, payload: bytes) -> Command:
    """Validate ``payload`` (a msgpack map, or empty for no arguments) for ``verb``."""
    checked = _verb(verb)
    args = _args(checked, payload)
    match checked:
        case Verb.START:
            return StartCommand(
                table=_path(args["table"], "table") if "table" in args else None,
                x0=_pose(args["x0"], "x0") if "x0" in args else None,
                check_x0=_bool(args["check_x0"], "check_x0") if "check_x0" in args else True,
                at_wall_s=_instant(args["at"], "at") if "at" in args else None,
            )
        case Verb.STOP:
            return StopCommand()
        case Verb.LOAD:
            return LoadCommand(table=_path(args["table"], "table"))


def encode_reply(reply: CommandReply, *, verb: str) -> bytes:
    """Reply payload: map with ok, error (str or nil), verb, and mode/detail when set."""
    body: dict[str, object] = {"ok": reply.ok, "error": reply.error, "verb": verb[:40]}
    if reply.mode is not None:
        body["mode"] = reply.mode
    if reply.detail is not None:
        body["detail"] = reply.detail
    if reply.applied_wall_s is not None:
        body["applied_wall_s"] = reply.applied_wall_s
    payload: bytes = msgpack.packb(body, use_bin_type=True)
    return payload


def decode_reply(payload: bytes) -> CommandReply:
    """Client side: decode a reply payload; raise CommandError when it is not a reply."""
    try:
        body = msgpack.unpackb(payload, raw=False)
    except (ValueError, TypeError, msgpack.UnpackException) as exc:
        raise CommandError(f"reply is not valid msgpack: {exc}") from None
    if not isinstance(body, dict) or not isinstance(body.get("ok"), bool):
        raise CommandError("reply must be a map with a bool 'ok'")
    error, mode, detail = body.get("error"), body.get("mode"), body.get("detail")
    applied = body.get("applied_wall_s")  # absent from older daemons' replies
    return CommandReply(
        ok=body["ok"],
        error=error if isinstance(error, str) else None,
        mode=mode if isinstance(mode, str) else None,
        detail=detail if isinstance(detail, str) else None,
        applied_wall_s=(
            float(applied) if isinstance(applied, int | float) and applied is not True else None
        ),
    )
