"""KobukiOptions: the Kobuki driver's options (the config's ``[kobuki]``); a
``kobuki:///dev/kobuki`` URL's path, when given, is the serial device (it wins over ``port``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from drivers.driver_url import DriverUrl
from drivers.options import require

__all__ = ["KobukiOptions", "options_for_url"]


@dataclass(frozen=True)
class KobukiOptions:
    """[kobuki]: the serial link. port: a device path or a pyserial URL, used when the
    driver URL names no device."""

    port: str = "/dev/kobuki"
    watchdog_s: float = 0.5
    connect_timeout_s: float = 3.0
    use_gyro_heading: bool = True

    def check(self, key: str) -> None:
        """Validate the values."""
        require(bool(self.port), f"{key}.port", "must name a device or URL")
        require(0.0 < self.watchdog_s <= 0.5, f"{key}.watchdog_s", "must be in (0, 0.5]")
        require(self.connect_timeout_s > 0.0, f"{key}.connect_timeout_s", "must be > 0")


def options_for_url(url: DriverUrl, options: KobukiOptions) -> KobukiOptions:
    """``options`` with the URL's device, if it names one."""
    url.only(path=True)
    return dataclasses.replace(options, port=url.path) if url.path else options
