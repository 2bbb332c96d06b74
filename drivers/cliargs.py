"""Argument types shared by the drivers' command lines (simulators and probes) and qbotd's.

``gains/argtypes.py`` is gains' copy of the number types here (gains may not import
drivers); ``tests/test_argtypes.py`` holds the two to the same names and behaviour.
Each parses one argparse value or raises ``argparse.ArgumentTypeError`` with a message
naming the value, so a bad flag exits 2 with one clear line. :func:`pose_argv` lets a pose
with a negative first value follow its flag (``--x0 -0.5,0,1``) as well as ``--x0=-0.5,0,1``.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from collections.abc import Callable, Collection, Sequence

from drivers.hal import Pose2D

__all__ = [
    "POSE_FLAGS",
    "bounded",
    "finite",
    "float_list",
    "fraction",
    "int_at_least",
    "non_negative",
    "port",
    "pose",
    "pose_argv",
    "positive",
    "probability",
]

POSE_FLAGS = ("--x0",)
_NEGATIVE_VALUE = re.compile(r"-[0-9.]")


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


def port(text: str) -> int:
    """A UDP/TCP port number, 0 (any free port) to 65535."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"not a UDP port: {text}")
    return value


def pose(text: str) -> Pose2D:
    """``X,Y,THETA`` in metres and radians."""
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"expected X,Y,THETA (m, m, rad), got {text!r}")
    try:
        x, y, theta = (finite(p) for p in parts)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"pose values must be finite numbers, got {text!r}"
        ) from None
    return Pose2D(x, y, theta)


def bounded(low: float, high: float, unit: str) -> Callable[[str], float]:
    """A type: a finite float in [low, high] (the message gives the range and the unit)."""

    def parse(text: str) -> float:
        value = finite(text)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be in [{low:g}, {high:g}] {unit}, got {text!r}")
        return value

    return parse


def pose_argv(argv: Sequence[str] | None = None, flags: Collection[str] = POSE_FLAGS) -> list[str]:
    """``argv`` (default ``sys.argv[1:]``) with ``--x0 -0.5,0,1`` joined into ``--x0=-0.5,0,1``.

    argparse takes a word that starts with '-' for an option unless it is one plain
    negative number, so ``-0.5,0,1`` after ``--x0`` would be "expected one argument".
    Only a pose flag followed by a word that starts like a negative number is joined;
    everything after ``--`` is left alone.
    """
    words = list(sys.argv[1:] if argv is None else argv)
    out: list[str] = []
    i = 0
    while i < len(words):
        word = words[i]
        if word == "--":
            out += words[i:]
            break
        if word in flags and i + 1 < len(words) and _NEGATIVE_VALUE.match(words[i + 1]):
            out.append(f"{word}={words[i + 1]}")
            i += 2
            continue
        out.append(word)
        i += 1
    return out
