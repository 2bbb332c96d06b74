"""Argument types of gains' command lines (``python -m gains``, its fit-nn and compare).

Each parses one argparse value or raises ``argparse.ArgumentTypeError`` with a message
naming the value, so a bad flag exits 2 with one clear line. gains may not import
drivers, so this is gains' copy of the number types of ``drivers/cliargs.py``;
``tests/test_argtypes.py`` holds the two to the same names and the same behaviour, so a
change to one that is not made to the other fails there.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

__all__ = [
    "bounded",
    "finite",
    "float_list",
    "fraction",
    "int_at_least",
    "non_negative",
    "positive",
    "probability",
]


def finite(text: str) -> float:
    """A finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def positive(text: str) -> float:
    """A finite float > 0."""
    value = finite(text)
    if value <= 0.0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def non_negative(text: str) -> float:
    """A finite float >= 0."""
    value = finite(text)
    if value < 0.0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return value


def probability(text: str) -> float:
    """A float in [0, 1]."""
    value = finite(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be in [0, 1], got {text!r}")
    return value


def fraction(text: str) -> float:
    """A float in (0, 1), both ends left out."""
    value = finite(text)
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"must be a number in (0, 1), got {text!r}")
    return value


def int_at_least(low: int) -> Callable[[str], int]:
    """A type: a whole number >= low."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be >= {low}, got {text!r}")
        return value

    return parse


def float_list(size: int) -> Callable[[str], list[float]]:
    """A type: ``size`` comma-separated finite floats (empty items are skipped)."""

    def parse(text: str) -> list[float]:
        parts = [p for p in text.split(",") if p.strip()]
        if len(parts) != size:
            raise argparse.ArgumentTypeError(
                f"expected {size} comma-separated values, got {text!r}"
            )
        return [finite(p) for p in parts]

    return parse


def bounded(low: float, high: float, unit: str) -> Callable[[str], float]:
    """A type: a finite float in [low, high] (the message gives the range and the unit)."""

    def parse(text: str) -> float:
        value = finite(text)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be in [{low:g}, {high:g}] {unit}, got {text!r}")
        return value

    return parse
