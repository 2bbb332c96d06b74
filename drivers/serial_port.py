"""The one edge where a byte port is opened: pyserial URLs (device paths, pty paths, loop://, spy://)."""

from __future__ import annotations

from typing import Final

import serial

from drivers.errors import NotConnectedError
from drivers.hal import Port

__all__ = ["open_port"]

# Short, so a reader thread notices silence and shutdown quickly (the official 4 s is too
# long). The Kobuki driver reads a tty or pty on its descriptor with its own waits (see
# drivers.kobuki.link); a port read through pyserial (loop://, spy://) waits this long,
# so its listening reader's view of the base's silence advances in steps of this (see
# drivers.kobuki.silence) and a quiet base is seen within the limit plus 10 ms.
_READ_TIMEOUT_S: Final = 0.01
_WRITE_TIMEOUT_S: Final = 0.5


def open_port(url: str, *, baud_rate: int = 115200) -> Port:
    """Open ``url`` raw at 8N1 without flow control; NotConnectedError if it cannot be opened."""
    try:
        port: Port = serial.serial_for_url(
            url,
            baudrate=baud_rate,
            bytesize=serial.EIGHTBITS,
            parity=serial.PARITY_NONE,
            stopbits=serial.STOPBITS_ONE,
            xonxoff=False,
            rtscts=False,
            timeout=_READ_TIMEOUT_S,
            write_timeout=_WRITE_TIMEOUT_S,
            exclusive=True,
        )
    except (serial.SerialException, OSError, ValueError) as exc:
        raise NotConnectedError(f"cannot open {url}: {exc}") from exc
    return port
