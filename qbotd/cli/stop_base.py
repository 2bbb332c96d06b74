"""``qbotd stop-base``: stop the configured base without the daemon (systemd's ExecStopPost).

Runs after the service exits, however it exited (a crash included): it opens the base the
config's ``[drivers] base`` names through the driver registry, commands a stop and closes
it (a driver's close waits, bounded, for the base to confirm it is at rest). An in-process
base (``plant:``) has nothing that outlives the daemon.

Exit status: 0 stopped (or nothing to stop), 1 the base could not be opened or stopped,
2 a bad config, 3 the base's driver cannot stop it without the daemon.
"""

from __future__ import annotations

import logging

from drivers.registry import default_registry
from qbotd.config import Config
from qbotd.runtime.driver_factory import StartupError, open_configured_base

__all__ = ["EXIT_CANNOT_STOP_ALONE", "EXIT_FAILED", "EXIT_STOPPED", "stop_base"]

logger = logging.getLogger(__name__)

EXIT_STOPPED = 0
EXIT_FAILED = 1
EXIT_CANNOT_STOP_ALONE = 3


def stop_base(config: Config) -> int:
    """Stop the configured base; the exit status (see the module's docstring)."""
    url = config.drivers.base
    spec = default_registry().spec(url.scheme, url.key)
    if not spec.stops_alone:
        if spec.paired:  # in-process: the base went with the daemon
            logger.info("base %s runs inside the daemon: nothing to stop", url)
            return EXIT_STOPPED
        logger.error("base %s: its driver cannot stop it without the daemon", url)
        return EXIT_CANNOT_STOP_ALONE
    try:
        base = open_configured_base(config)
    except StartupError as exc:
        logger.error("cannot stop the base: %s", exc)
        return EXIT_FAILED
    try:
        base.stop()
    except Exception as exc:
        logger.error("cannot stop the base %s: %s", url, exc)
        return EXIT_FAILED
    finally:
        base.close()  # commands zero until the base confirms (bounded) and closes the link
    logger.info("stop sent to %s", url)
    return EXIT_STOPPED
