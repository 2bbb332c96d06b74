"""A gain table whose K(t) comes from its fitted networks: the thesis's approach in the loop.

:class:`NetworkGainTable` is a :class:`GainTable` (same reference, grid, arrays and
provenance, so x*(t) and u*(t) are still the table's, evaluated exactly) whose every
evaluation of K_lqr(t), ``gain_at`` and the loop's ``gains_at``, is the six networks'.
The controller takes it where it takes a table and never knows the difference.

``gains_at`` is plain Python floats, like the table's: two tanh layers of 7 neurons per
entry, unrolled, with the output normalisation folded into the last layer. It touches no
numpy and no shared buffer (so any thread may call it), allocates only small lists, and
equals :meth:`NetworkGains.evaluate` to rounding (``tests/gains/test_nn_table.py``).
"""

from __future__ import annotations

import math
import statistics
import time
import timeit
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gains.nn import HIDDEN, NetworkGains
from gains.reference import FloatArray
from gains.table import GainTable

__all__ = ["NetworkGainTable", "TickCost", "measure_tick_cost"]

Six = tuple[float, float, float, float, float, float]
# One entry's network as floats: layer 1 (w0, b0, ..., w6, b6), layer 2 rows (7 weights,
# bias, output weight scaled by scale / 2), and the output bias (scaled, plus the centre).
_Entry = tuple[tuple[float, ...], tuple[tuple[float, ...], ...], float]


def _entries(network: NetworkGains) -> tuple[_Entry, ...]:
    out = []
    h = HIDDEN
    for e in range(6):
        p = network.params[e].tolist()
        half = 0.5 * float(network.scale[e])
        layer1 = tuple(v for pair in zip(p[0:h], p[h : 2 * h], strict=True) for v in pair)
        rows = tuple(
            (*p[2 * h + h * i : 3 * h + h * i], p[2 * h + h * h + i], p[3 * h + h * h + i] * half)
            for i in range(h)
        )
        entries = (layer1, rows, p[-1] * half + float(network.center[e]))
        out.append(entries)
    return tuple(out)


class NetworkGainTable(GainTable):
    """``table`` with K(t) from ``network`` (fitted to it: checked on construction).

    Everything but K is the table's: times, gains (the values the networks were fitted
    to), reference, weights, meta. ``network`` is the NetworkGains behind ``gain_at``.
    Read-only after construction.
    """

    __slots__ = ("_entries", "_x_per_s", "network")

    def __init__(self, table: GainTable, network: NetworkGains) -> None:
        network.check_matches(table)
        for name in GainTable.__slots__:
            object.__setattr__(self, name, getattr(table, name))
        self.network = network
        self._entries = _entries(network)
        self._x_per_s = 2.0 / network.duration_s

    def gain_at(self, t: float, out: FloatArray | None = None) -> FloatArray:
        """K(t) from the networks as a (2, 3) array, t in [0, duration]; into ``out`` if given."""
        if out is not None and out.shape != (2, 3):
            raise ValueError(f"out must have shape (2, 3), got {out.shape}")
        return self.network.gain_at(t, out)

    def gains_at(self, t: float) -> Six:
        """K(t) from the networks as six floats (row-major), t in [0, duration]."""
        if not 0.0 <= t <= self._duration_s:
            raise ValueError(f"t = {t} s is outside the networks' [0, {self.duration}] s")
        x = t * self._x_per_s - 1.0
        tanh = math.tanh
        k = []
        for (w0, c0, w1, c1, w2, c2, w3, c3, w4, c4, w5, c5, w6, c6), rows, s in self._entries:
            a, b, c = tanh(w0 * x + c0), tanh(w1 * x + c1), tanh(w2 * x + c2)
            d, e, f, g = tanh(w3 * x + c3), tanh(w4 * x + c4), tanh(w5 * x + c5), tanh(w6 * x + c6)
            for r0, r1, r2, r3, r4, r5, r6, b2, o in rows:
                s += o * tanh(b2 + r0 * a + r1 * b + r2 * c + r3 * d + r4 * e + r5 * f + r6 * g)
            k.append(s)
        return (k[0], k[1], k[2], k[3], k[4], k[5])


@dataclass(frozen=True, slots=True)
class TickCost:
    """Microseconds per call of each per-tick evaluation, measured in the same run.

    ``*_us``: back to back (warm caches), best of 5; ``*_cold_us``: the median of single
    calls each after a 2 ms sleep and a pass over 32 MB (as a tick after the loop has
    slept), None unless asked for. ``network_numpy``: NetworkGains.gain_at, the array form.
    """

    table_us: float
    network_us: float
    network_numpy_us: float
    calls: int
    table_cold_us: float | None = None
    network_cold_us: float | None = None
    network_numpy_cold_us: float | None = None


def _cold_us(evaluate: Callable[[float], object], times: list[float]) -> float:
    junk = np.ones(4_000_000)
    costs = []
    for t in times:
        junk.sum()
        time.sleep(0.002)
        start = time.perf_counter()
        evaluate(t)
        costs.append(time.perf_counter() - start)
    return 1e6 * statistics.median(costs)


def measure_tick_cost(
    table: GainTable, network: NetworkGains, calls: int = 20_000, cold_calls: int = 0
) -> TickCost:
    """Time ``gains_at`` of the table and of its networks (and the networks' numpy
    ``gain_at``) at the same ``calls`` times spread over the horizon; ``cold_calls`` > 0
    also times single calls on a cold cache (TickCost)."""
    nt = NetworkGainTable(table, network)
    times = np.linspace(0.0, table.duration, calls).tolist()
    forms: tuple[Callable[[float], object], ...] = (table.gains_at, nt.gains_at, network.gain_at)

    def warm(evaluate: Callable[[float], object]) -> float:
        return 1e6 * min(timeit.repeat(lambda: [evaluate(t) for t in times], number=1, repeat=5))

    warm_us = [warm(f) / calls for f in forms]
    cold: list[float | None] = [None, None, None]
    if cold_calls > 0:
        few = np.linspace(0.0, table.duration, cold_calls).tolist()
        cold = [_cold_us(f, few) for f in forms]
    return TickCost(
        table_us=warm_us[0],
        network_us=warm_us[1],
        network_numpy_us=warm_us[2],
        calls=calls,
        table_cold_us=cold[0],
        network_cold_us=cold[1],
        network_numpy_cold_us=cold[2],
    )
