"""The drivers' own decoding benchmarks, by name, for a report that does not know them.

Each entry measures one driver's decoder beside the simple way in the same run
(``python -m drivers.natnet.bench``, ``python -m drivers.kobuki.bench``) and returns its
figures as a dataclass; its argument is how long, in seconds, the measurement takes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Final

from drivers.kobuki.bench import decode_rates as _kobuki_rates
from drivers.natnet.bench import decode_rates as _natnet_rates

__all__ = ["DECODE_BENCHMARKS"]

# name -> (title, the benchmark): the report's section names.
DECODE_BENCHMARKS: Final[dict[str, tuple[str, Callable[[float], object]]]] = {
    "natnet": ("NatNet decoding", _natnet_rates),
    "kobuki": ("Kobuki decoding", _kobuki_rates),
}
