"""Argument types of gains' command lines (``python -m gains``, its fit-nn and compare).

Each parses one argparse value or raises ``argparse.ArgumentTypeError`` with a message
naming the value, so a bad flag exits 2 with one clear line. gains may not import
drivers, so it has its own module of the number types of ``drivers/cliargs.py``, written
as one check each; ``tests/test_argtypes.py`` holds the two to the same names and the
same values and messages, so a change to one that is not made to the other fails there.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import Final, TypeVar

__all__ = [  # in the order they are defined; the same names as drivers/cliargs.py's types
    "finite", "positive", "non_negative", "probability", "fraction", "bounded", "int_at_least",
    "float_list",
]  # fmt: skip

N = TypeVar("N", int, float)


def finite(text: str) -> float:
    """A finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if math.isfinite(value):
        return value
    raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None


def _within(
    parse: Callable[[str], N], ok: Callable[[N], bool], what: str
) -> Callable[[str], N]:
    """A type: ``parse``'s value where ``ok`` holds, else "must be <what>, got <text>"."""

    def checked(text: str) -> N:
        value = parse(text)
        if ok(value):
            return value
        raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}")

    return checked


# The number types as one check each (drivers/cliargs.py spells each out).
positive: Final = _within(finite, lambda v: v > 0.0, "> 0")
non_negative: Final = _within(finite, lambda v: v >= 0.0, ">= 0")
probability: Final = _within(finite, lambda v: 0.0 <= v <= 1.0, "in [0, 1]")
fraction: Final = _within(finite, lambda v: 0.0 < v < 1.0, "a number in (0, 1)")


def bounded(low: float, high: float, unit: str) -> Callable[[str], float]:
    """A type: a finite float in [low, high] (the message gives the range and the unit)."""
    return _within(finite, lambda v: low <= v <= high, f"in [{low:g}, {high:g}] {unit}")


def int_at_least(low: int) -> Callable[[str], int]:
    """A type: a whole number >= low."""
    return _within(_integer, lambda v: v >= low, f">= {low}")


def float_list(size: int) -> Callable[[str], list[float]]:
    """A type: ``size`` comma-separated finite floats (empty items are skipped)."""

    def parse(text: str) -> list[float]:
        parts = [p for p in text.split(",") if p.strip()]
        if len(parts) == size:
            return [finite(p) for p in parts]
        raise argparse.ArgumentTypeError(f"expected {size} comma-separated values, got {text!r}")

    return parse
