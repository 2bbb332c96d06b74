"""Shared by the recording tests: a reference path and a bounded wait."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np


def circle(points: int = 400) -> np.ndarray:
    """The default circle (r = 0.5 m) as ``points`` (x, y) rows."""
    angles = np.linspace(0.0, 2 * math.pi, points)
    return np.column_stack((0.5 * np.cos(angles), 0.5 * np.sin(angles)))


def wait_until(predicate: Callable[[], object], timeout_s: float, poll_s: float = 0.01) -> bool:
    """Poll ``predicate`` every ``poll_s`` until it holds or ``timeout_s`` passes."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(poll_s)
    return False
