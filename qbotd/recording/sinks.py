"""Closing a Rerun stream without waiting for good on a failed sink."""

from __future__ import annotations

import logging
import threading
from typing import Final

import rerun as rr

__all__ = ["DISCONNECT_TIMEOUT_S", "FAILED_DISCONNECT_S", "disconnect"]

logger = logging.getLogger(__name__)

DISCONNECT_TIMEOUT_S: Final = 5.0  # a healthy stream closes in well under 0.1 s
FAILED_DISCONNECT_S: Final = 0.5  # a failed one at once, or never (then it is abandoned)


def disconnect(stream: rr.RecordingStream, timeout_s: float = DISCONNECT_TIMEOUT_S) -> None:
    """Close the stream's sinks, waiting at most ``timeout_s``.

    Rerun's disconnect flushes the old sinks without a time limit, and a file sink whose
    writer failed (a full disk) can leave that flush waiting for good; it then runs on in a
    thread of its own, abandoned, so the caller (the recordings manager) goes on.
    """

    def run() -> None:
        try:
            stream.disconnect()
        except (RuntimeError, OSError) as exc:
            logger.debug("disconnecting a recording stream: %s", exc)

    closer = threading.Thread(target=run, name="qbotd-recorder-close", daemon=True)
    closer.start()
    closer.join(timeout_s)
    if closer.is_alive():
        logger.warning("a recording stream did not close within %.1f s; abandoned", timeout_s)
        # Rerun's own at-exit shutdown would wait for that stream too and hang the exit;
        # qbotd closes every healthy recording itself before it exits, so drop the hook.
        rr.unregister_shutdown()
