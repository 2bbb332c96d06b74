"""``qbotd stop-base``: stop the Kobuki without the daemon (systemd's ExecStopPost).

Runs after the service exits, however it exited (a crash included): it opens the serial
port itself and writes a zero base-control packet a few times. Nothing to do for a
plant configuration.
"""

from __future__ import annotations

import logging
import time

from drivers.errors import DriverError
from drivers.kobuki.commands import BaseControl, encode_packet
from drivers.serial_port import open_port
from qbotd.config import Config

__all__ = ["stop_base"]

logger = logging.getLogger(__name__)

_REPEATS = 3


def stop_base(config: Config, *, repeats: int = _REPEATS) -> int:
    """Write stop packets to the configured base; 0 when sent (or nothing to stop), 1 if not."""
    if config.drive_sink != "kobuki":
        logger.info("drive sink is %s: nothing to stop", config.drive_sink)
        return 0
    try:
        port = open_port(config.kobuki.port)
    except DriverError as exc:
        logger.error("cannot stop the base: %s", exc)
        return 1
    packet = encode_packet(BaseControl(0, 0))
    try:
        for _ in range(repeats):
            port.write(packet)
            time.sleep(0.02)
    except OSError as exc:
        logger.error("stop packet not written to %s: %s", config.kobuki.port, exc)
        return 1
    finally:
        port.close()
    logger.info("stop sent to %s", config.kobuki.port)
    return 0
