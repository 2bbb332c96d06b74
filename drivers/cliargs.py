"""Argument types shared by the drivers' command lines (simulators and probes).

Each parses one argparse value or raises ``argparse.ArgumentTypeError`` with a message
naming the value, so a bad flag exits 2 with one clear line.
"""

from __future__ import annotations

import argparse
import math

from drivers.hal import Pose2D

__all__ = ["finite", "non_negative", "port", "pose", "positive", "probability"]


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
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return value


def non_negative(text: str) -> float:
    """A finite float >= 0."""
    value = finite(text)
    if value < 0.0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return value


def probability(text: str) -> float:
    """A float in [0, 1]."""
    value = finite(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be in [0, 1], got {text!r}")
    return value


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
