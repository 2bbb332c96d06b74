"""NatNetOptions: the NatNet pose source's options (the config's ``[natnet]``), and what a
``natnet://HOST[:COMMAND_PORT]?body=ID&multicast=GROUP&data_port=P&local=IP&rotation=RAD``
URL changes.

``check`` validates the values' form at load time; ``check_host`` what depends on this
machine (the server's name resolves, the local interface is one of its addresses),
called before the client starts, so that ``qbotd stop-base`` and checking a lab's config
elsewhere never depend on the network.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Final

from drivers.driver_url import DriverUrl
from drivers.natnet.addresses import (
    NatNetAddressError,
    check_host,
    check_ipv4,
    check_local_address,
    check_multicast_group,
    resolve_ipv4,
)
from drivers.options import DriverOptionError, require

__all__ = ["URL_PARAMETERS", "NatNetOptions", "options_for_url"]


@dataclass(frozen=True)
class NatNetOptions:
    """[natnet]: the Motive server and the rigid body (the URL's parts win over these)."""

    server: str = "127.0.0.1"
    command_port: int = 1510
    data_port: int = 1511
    multicast_group: str = ""
    local_interface: str = "127.0.0.1"
    rigid_body_id: int = 1
    up_axis: str = "y"
    yaw_offset_rad: float = 0.0
    fixed_latency_s: float = 0.01
    connect_timeout_s: float = 3.0
    resync_frames: int = 3
    first_pose_timeout_s: float = 20.0
    diagnosis_log_period_s: float = 30.0
    frame_rotation_rad: float = 0.0

    def check(self, key: str) -> None:
        """Validate the values."""
        require(0 < self.command_port < 65536, f"{key}.command_port", "must be a UDP port 1-65535")
        require(0 <= self.data_port < 65536, f"{key}.data_port", "must be a UDP port (0: any free)")
        _address(check_host, self.server, f"{key}.server")
        _address(check_ipv4, self.local_interface, f"{key}.local_interface")
        if self.multicast_group:
            _address(check_multicast_group, self.multicast_group, f"{key}.multicast_group")
        require(self.rigid_body_id >= 0, f"{key}.rigid_body_id", "must be >= 0")
        require(self.up_axis in ("y", "z"), f"{key}.up_axis", "must be 'y' or 'z'")
        require(math.isfinite(self.frame_rotation_rad), f"{key}.frame_rotation_rad",
                "must be a finite angle, rad")  # fmt: skip
        require(self.fixed_latency_s >= 0.0, f"{key}.fixed_latency_s", "must be >= 0")
        require(self.connect_timeout_s > 0.0, f"{key}.connect_timeout_s", "must be > 0")
        require(
            2 <= self.resync_frames <= 1000,
            f"{key}.resync_frames",
            "must be in [2, 1000] (late frames in a row before the numbering is adopted)",
        )
        require(self.first_pose_timeout_s >= 0.0, f"{key}.first_pose_timeout_s",
                "must be >= 0 (0: wait for the rigid body forever)")  # fmt: skip
        require(self.diagnosis_log_period_s >= 0.0, f"{key}.diagnosis_log_period_s",
                "must be >= 0 (0: never log the diagnosis)")  # fmt: skip

    def check_host(self, key: str) -> None:
        """Validate what depends on this machine: the server resolves, the interface exists."""
        _address(resolve_ipv4, self.server, f"{key}.server")
        _address(check_local_address, self.local_interface, f"{key}.local_interface")


def _address(check: Callable[[str], object], value: str, key: str) -> None:
    try:
        check(value)
    except NatNetAddressError as exc:
        raise DriverOptionError(f"{key}: {exc}") from None


# URL query parameter -> option it sets (and the option's type)
URL_PARAMETERS: Final = {
    "body": ("rigid_body_id", int),
    "multicast": ("multicast_group", str),
    "data_port": ("data_port", int),
    "local": ("local_interface", str),
    "rotation": ("frame_rotation_rad", float),
}


def options_for_url(url: DriverUrl, options: NatNetOptions, section: str) -> NatNetOptions:
    """``options`` (the config's ``section``) with what ``url`` names (host, command port,
    parameters), checked: an error in what the URL set names the URL."""
    url.only(query=tuple(URL_PARAMETERS), authority=True)
    changes: dict[str, object] = {}
    if url.host:
        changes["server"] = url.host
    if url.port is not None:
        changes["command_port"] = url.port
    for name, text in url.query.items():
        field, kind = URL_PARAMETERS[name]
        try:
            changes[field] = kind(text)
        except ValueError:
            raise url.error(f"{name} must be {kind.__name__}, got {text!r}") from None
    options.check(section)
    merged = dataclasses.replace(options, **changes)  # type: ignore[arg-type]
    try:
        merged.check(section)
    except DriverOptionError as exc:
        raise url.error(str(exc).removeprefix(f"{section}.")) from None
    return merged
