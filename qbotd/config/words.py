"""Config values that take one of a few words: their ``Literal`` types and the one check.

The type checker sees each field as its ``Literal`` (``state_publish: StatePublish``), so
code that compares a field against a word it cannot take fails ``mypy``; the section's
``check`` holds the loaded value to the same words with :func:`require_word`, whose error
names the key and every allowed word. The loader (``qbotd.config.loader``) coerces a
field by its runtime type, which is ``str`` for these: each section module imports the
types under ``TYPE_CHECKING`` and binds the names to ``str`` otherwise (the words are
written once, here).
"""

from __future__ import annotations

import typing
from typing import Any, Literal

from qbotd.config.errors import ConfigError

__all__ = [
    "GainsSource",
    "GateKind",
    "RegionLookup",
    "StartOn",
    "StatePublish",
    "require_word",
    "words_of",
]

StatePublish = Literal["thread", "loop"]  # [telemetry] state_publish
StartOn = Literal["motion", "command"]  # [run] start_on
GateKind = Literal["ellipse", "region", "none"]  # [start_gate] kind
RegionLookup = Literal["nearest", "cell"]  # [start_gate] region_lookup
GainsSource = Literal["table", "network"]  # [gains] source


def words_of(words: Any) -> tuple[str, ...]:
    """The words of a ``Literal`` type, in their written order."""
    return tuple(typing.get_args(words))


def require_word(value: object, key: str, words: Any) -> None:
    """Raise ConfigError("key: must be 'a', 'b' or 'c', got 'x'") unless value is a word."""
    allowed = words_of(words)
    if value not in allowed:
        quoted = [repr(w) for w in allowed]
        listed = quoted[0] if len(quoted) == 1 else f"{', '.join(quoted[:-1])} or {quoted[-1]}"
        raise ConfigError(f"{key}: must be {listed}, got {value!r}")
