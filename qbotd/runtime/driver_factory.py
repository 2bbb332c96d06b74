"""The drivers the config names, opened through the registry (``drivers.registry``).

The daemon knows no concrete driver: ``[drivers] base`` and ``pose`` are URLs, each
scheme's options come from its section. Start-up failures are StartupError with a
diagnosis a user can act on; a bad URL or option found only now is a ConfigError.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

from drivers.errors import DriverError
from drivers.hal import Base, PoseSource
from drivers.options import DriverOptionError
from drivers.registry import DriverContext, default_registry, preflight
from qbotd.config import Config, ConfigError

__all__ = ["Drivers", "StartupError", "driver_context", "make_drivers"]

logger = logging.getLogger(__name__)


class StartupError(RuntimeError):
    """A driver could not be brought up; the message says what to check."""


@dataclass
class Drivers:
    """The opened drivers; names: the URL of each, for the status."""

    base: Base
    pose: PoseSource
    names: dict[str, str] = field(default_factory=dict)

    def close(self) -> None:
        """Stop the base (explicitly) and close everything."""
        try:
            self.base.stop()
        finally:
            self.pose.close()
            self.base.close()


def driver_context(config: Config) -> DriverContext:
    """What every driver is told: the one silence limit, the axle, the pose's freshness."""
    return DriverContext(
        silence_limit_s=config.safety.feedback_timeout_s,
        wheel_base_m=config.run.wheel_base_m,
        pose_fresh_s=config.safety.pose_fresh_s,
    )


def open_configured_base(config: Config) -> Base:
    """The base alone (``qbotd stop-base``); ConfigError, or StartupError if it cannot open."""
    url = config.drivers.base
    registry = default_registry()
    try:
        options = config.driver_options(registry.spec(url.scheme, url.key))
        return registry.open_base(url, options, driver_context(config))
    except DriverOptionError as exc:
        raise ConfigError(str(exc)) from None
    except DriverError as exc:
        raise StartupError(str(exc)) from exc


def make_drivers(config: Config) -> Drivers:
    """Open the drivers the config names (raises ConfigError or StartupError)."""
    d = config.drivers
    registry = default_registry()
    context = driver_context(config)
    try:
        preflight((d.pose, d.base), config.driver_options, registry)
        pose_options = config.driver_options(registry.spec(d.pose.scheme, d.pose.key))
    except DriverOptionError as exc:
        raise ConfigError(str(exc)) from None
    base = open_configured_base(config)
    try:
        pose = registry.open_pose_source(d.pose, pose_options, context, base=base)
    except DriverOptionError as exc:
        base.close()
        raise ConfigError(str(exc)) from None
    except DriverError as exc:
        base.close()
        raise StartupError(str(exc)) from exc
    except Exception:
        base.close()
        raise
    logger.info("drivers: base %s, pose %s", d.base, d.pose)
    return Drivers(base, pose, {"base": str(d.base), "pose": str(d.pose)})
