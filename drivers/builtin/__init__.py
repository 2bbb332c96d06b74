"""The built-in driver schemes: ``kobuki``, ``natnet``, ``odometry``, ``plant``.

Each scheme's factories import their driver when called, so listing the schemes (the
config's check) opens nothing and imports no serial or socket code.
"""

from __future__ import annotations

from typing import Final

from drivers.builtin.kobuki import KOBUKI
from drivers.builtin.natnet import NATNET
from drivers.builtin.plant import ODOMETRY, PLANT
from drivers.registry import DriverSpec

__all__ = ["BUILTIN_DRIVERS"]

BUILTIN_DRIVERS: Final[tuple[DriverSpec, ...]] = (KOBUKI, NATNET, ODOMETRY, PLANT)
