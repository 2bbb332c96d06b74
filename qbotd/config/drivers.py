"""Config sections of the drivers: [natnet], [kobuki], [plant]."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from drivers.natnet.addresses import (
    NatNetAddressError,
    check_host,
    check_ipv4,
    check_local_address,
    check_multicast_group,
    resolve_ipv4,
)
from qbotd.config.errors import ConfigError
from qbotd.config.errors import require as _require

__all__ = ["KobukiSection", "NatNetSection", "PlantSection"]


@dataclass(frozen=True)
class NatNetSection:
    """[natnet]: the Motive server and the rigid body.

    ``check`` validates the values' form at load time; ``check_host`` what depends on this
    machine (the server's name resolves, the local interface is one of its addresses),
    called before the NatNet client starts, so that ``qbotd stop-base`` and checking a
    lab's config elsewhere never depend on the network.
    """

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

    def check(self, key: str) -> None:
        """Validate the values."""
        _require(0 < self.command_port < 65536, f"{key}.command_port", "must be a UDP port 1-65535")
        _require(
            0 <= self.data_port < 65536, f"{key}.data_port", "must be a UDP port (0: any free)"
        )
        _address(check_host, self.server, f"{key}.server")
        _address(check_ipv4, self.local_interface, f"{key}.local_interface")
        if self.multicast_group:
            _address(check_multicast_group, self.multicast_group, f"{key}.multicast_group")
        _require(self.up_axis in ("y", "z"), f"{key}.up_axis", "must be 'y' or 'z'")
        _require(self.fixed_latency_s >= 0.0, f"{key}.fixed_latency_s", "must be >= 0")
        _require(self.connect_timeout_s > 0.0, f"{key}.connect_timeout_s", "must be > 0")
        _require(
            2 <= self.resync_frames <= 1000,
            f"{key}.resync_frames",
            "must be in [2, 1000] (late frames in a row before the numbering is adopted)",
        )
        _require(
            self.first_pose_timeout_s >= 0.0,
            f"{key}.first_pose_timeout_s",
            "must be >= 0 (0: wait for the rigid body forever)",
        )
        _require(
            self.diagnosis_log_period_s >= 0.0,
            f"{key}.diagnosis_log_period_s",
            "must be >= 0 (0: never log the diagnosis)",
        )

    def check_host(self, key: str) -> None:
        """Validate what depends on this machine: the server resolves, the interface exists."""
        _address(resolve_ipv4, self.server, f"{key}.server")
        _address(check_local_address, self.local_interface, f"{key}.local_interface")


def _address(check: Callable[[str], object], value: str, key: str) -> None:
    try:
        check(value)
    except NatNetAddressError as exc:
        raise ConfigError(f"{key}: {exc}") from None


@dataclass(frozen=True)
class KobukiSection:
    """[kobuki]: the serial link."""

    port: str = "/dev/kobuki"
    watchdog_s: float = 0.5
    connect_timeout_s: float = 3.0
    use_gyro_heading: bool = True
    odometry_start_pose: tuple[float, float, float] = (0.4, 0.0, math.pi / 2)

    def check(self, key: str) -> None:
        """Validate the values."""
        _require(bool(self.port), f"{key}.port", "must name a device or URL")
        _require(0.0 < self.watchdog_s <= 0.5, f"{key}.watchdog_s", "must be in (0, 0.5]")
        _require(self.connect_timeout_s > 0.0, f"{key}.connect_timeout_s", "must be > 0")


@dataclass(frozen=True)
class PlantSection:
    """[plant]: the simulated robot's imperfections, in SI units.

    The in-process plant (pose = drive = plant, ``qbotd simulate``) takes all but
    ``bump_period_s``; ``qbotd sim`` hands every key to the world simulator as the flag of
    the same name (``qbotd.sim.plant_flags``), a flag winning over its key.
    """

    start_pose: tuple[float, float, float] = (0.4, 0.0, math.pi / 2)
    forward_speed_scale: float = 1.0
    omega_scale: float = 1.0
    actuation_latency_s: float = 0.0
    start_delay_s: float = 0.0
    pose_noise_m: float = 0.0
    angle_noise_rad: float = 0.0
    drop_fraction: float = 0.0
    bump_period_s: float = 0.0
    seed: int = 0

    def check(self, key: str) -> None:
        """Validate the values."""
        for name in ("forward_speed_scale", "omega_scale"):
            _require(0.0 < getattr(self, name) <= 2.0, f"{key}.{name}", "must be in (0, 2]")
        for name in ("actuation_latency_s", "start_delay_s", "pose_noise_m", "angle_noise_rad",
                     "bump_period_s"):  # fmt: skip
            _require(getattr(self, name) >= 0.0, f"{key}.{name}", "must be >= 0")
        _require(
            0.0 <= self.drop_fraction < 1.0,
            f"{key}.drop_fraction",
            "must be in [0, 1) (the share of mocap frames lost)",
        )
        _require(self.seed >= 0, f"{key}.seed", f"must be >= 0 (a numpy seed), got {self.seed}")
