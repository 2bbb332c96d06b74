"""``kobuki:///dev/kobuki``: the Kobuki serial base (options: ``[kobuki]``)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from drivers.driver_url import DriverUrl
from drivers.errors import NotConnectedError
from drivers.hal import Base
from drivers.kobuki.options import KobukiOptions, options_for_url
from drivers.options import build_options
from drivers.registry import DriverContext, DriverSpec

__all__ = ["KOBUKI"]

SECTION = "kobuki"


def _options(url: DriverUrl, table: Mapping[str, Any]) -> KobukiOptions:
    return options_for_url(url, build_options(KobukiOptions, table, SECTION))


def _check(url: DriverUrl, table: Mapping[str, Any]) -> None:
    _options(url, table)


def _open(url: DriverUrl, table: Mapping[str, Any], context: DriverContext) -> Base:
    from drivers.kobuki.driver import KobukiBase

    k = _options(url, table)
    # One silence limit: the driver goes offline at the same limit the daemon faults at.
    base = KobukiBase.from_url(
        k.port,
        watchdog_s=k.watchdog_s,
        stream_timeout_s=context.silence_limit_s,
        use_gyro_heading=k.use_gyro_heading,
    )
    if not base.wait_online(k.connect_timeout_s):
        health = base.health()
        base.close()
        raise NotConnectedError(
            f"no Kobuki feedback on {k.port} within {k.connect_timeout_s:g} s "
            f"(connected: {health.connected}, last error: {health.last_error}); check the cable, "
            "that the base is switched on, the udev rule (deploy/99-kobuki.rules) and the "
            "dialout group"
        )
    return base


KOBUKI = DriverSpec(
    "kobuki", open_base=_open, check=_check, section=SECTION,
    about="the Kobuki base on a serial device (the path) or any pyserial URL ([kobuki] port)",
)  # fmt: skip
