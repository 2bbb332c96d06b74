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
    """``options`` with the URL's device, if it names one, and its ``connect_timeout_s``."""
    url.only(query=("connect_timeout_s",), path=True)
    if url.path:
        options = dataclasses.replace(options, port=url.path)
    if "connect_timeout_s" in url.query:
        text = url.query["connect_timeout_s"]
        try:
            timeout_s = float(text)
        except ValueError:
            raise url.error(f"connect_timeout_s must be a number, got {text!r}") from None
        if not timeout_s > 0.0:
            raise url.error(f"connect_timeout_s must be > 0, got {text!r}")
        options = dataclasses.replace(options, connect_timeout_s=timeout_s)
    return options
