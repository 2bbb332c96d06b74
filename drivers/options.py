"""Driver options: each driver owns a frozen dataclass of its options, built from a table.

A table is what a config section holds (``[kobuki]``, ``[natnet]``, ``[plant]``, or the
section named like an outside driver's scheme): names to plain values. :func:`build_options`
turns it into the driver's dataclass (numbers to floats, lists to tuples, unknown names
refused) and runs its ``check(key)``; the daemon's config reports the error as it is, the
key already in full (``kobuki.watchdog_s: must be in (0, 0.5]``).

    DriverOptionError (DriverError, ValueError): a bad option or URL of a driver.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Mapping
from typing import Any, Protocol, TypeVar

from drivers.errors import DriverError

__all__ = ["CheckedOptions", "DriverOptionError", "build_options", "option_table", "require"]


class DriverOptionError(DriverError, ValueError):
    """A driver's option or URL is not valid; the message starts with the key."""


class CheckedOptions(Protocol):
    """An options dataclass: ``check(key)`` raises DriverOptionError naming ``key.name``."""

    def check(self, key: str) -> None: ...


T = TypeVar("T", bound=CheckedOptions)


def require(ok: bool, key: str, message: str) -> None:
    """Raise DriverOptionError("key: message") unless ``ok``."""
    if not ok:
        raise DriverOptionError(f"{key}: {message}")


def _value(key: str, hint: Any, value: Any) -> Any:
    if hint is float:
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        require(ok and math.isfinite(value), key, f"must be a finite number, got {value!r}")
        return float(value)
    if hint in (bool, int, str):
        ok = isinstance(value, hint) and (hint is bool or not isinstance(value, bool))
        require(ok, key, f"must be {hint.__name__}, got {value!r}")
        return value
    if typing.get_origin(hint) is tuple:
        args = typing.get_args(hint)
        require(isinstance(value, list | tuple), key, f"must be a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            args = (args[0],) * len(value)
        require(len(value) == len(args), key, f"must have {len(args)} items, got {len(value)}")
        pairs = enumerate(zip(args, value, strict=True))
        return tuple(_value(f"{key}[{i}]", a, v) for i, (a, v) in pairs)
    return value


def build_options(cls: type[T], table: Mapping[str, Any], key: str) -> T:
    """``cls`` from ``table`` (the section ``key``), checked; DriverOptionError if bad."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    for name in table:
        require(name in names, f"{key}.{name}", f"unknown key (known: {', '.join(sorted(names))})")
    options = cls(**{k: _value(f"{key}.{k}", hints[k], v) for k, v in table.items()})
    options.check(key)
    return options


def option_table(options: object) -> dict[str, Any]:
    """The table an options dataclass came from (for passing a typed section on)."""
    return {f.name: getattr(options, f.name) for f in dataclasses.fields(options)}  # type: ignore[arg-type]
