"""Config sections of the drivers: ``[drivers]`` (which, by URL) and the drivers' own options.

``[drivers] base`` and ``pose`` name the drivers by URL (``drivers.registry``). The option
sections are the drivers' own dataclasses (``[kobuki]``: drivers.kobuki.options, ``[natnet]``:
drivers.natnet.options, ``[plant]``: drivers.plant_options); the config only builds them
from their tables and reports their errors, key in full. A section named like an outside
driver's scheme is passed to it as a table.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from drivers.driver_url import DriverUrl
from drivers.kobuki.options import KobukiOptions as KobukiSection
from drivers.natnet.options import NatNetOptions as NatNetSection
from drivers.options import CheckedOptions, DriverOptionError
from drivers.plant_options import PlantOptions as PlantSection
from qbotd.config.errors import ConfigError

__all__ = ["DriversSection", "KobukiSection", "NatNetSection", "PlantSection", "check_section"]


def check_section(section: CheckedOptions, key: str) -> None:
    """``section.check(key)`` with a driver's error reported as a ConfigError."""
    try:
        section.check(key)
    except DriverOptionError as exc:
        raise ConfigError(str(exc)) from None


def _url(key: str, text: str) -> DriverUrl:
    return DriverUrl.parse(text, key)


@dataclass(frozen=True)
class DriversSection:
    """[drivers]: the base and the pose source, each a driver URL (parsed: ``base.scheme``;
    a str given in code, as ``config.replace(drivers__base="kobuki:")``, is parsed)."""

    base: DriverUrl = field(default_factory=lambda: _url("drivers.base", "plant:"))
    pose: DriverUrl = field(default_factory=lambda: _url("drivers.pose", "plant:"))

    def __post_init__(self) -> None:
        for name in ("base", "pose"):
            value: object = getattr(self, name)
            if isinstance(value, str):
                object.__setattr__(self, name, _url(f"drivers.{name}", value))

    @classmethod
    def of(cls, base: str, pose: str) -> DriversSection:
        """The section for these two URLs."""
        return cls(_url("drivers.base", base), _url("drivers.pose", pose))

    def check(self, key: str) -> None:
        """The URLs are parsed when built; the registry checks them with the whole config."""
