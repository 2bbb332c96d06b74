"""The simulated Motive's unicast clients: who gets frames, and who fell silent."""

from __future__ import annotations

import logging
import math

__all__ = ["UnicastClients"]

logger = logging.getLogger(__name__)

Address = tuple[str, int]


class UnicastClients:
    """Registered clients and when each was last heard. timeout_s: silent this long, dropped.

    Owned by the server's thread; other threads only take ``addresses()`` (a copy). The
    targets tuple is rebuilt only when a client comes or goes, and ``expire`` scans only
    once the earliest possible timeout has passed (keep-alives only postpone timeouts, so
    that bound is never late): a frame costs neither.
    """

    def __init__(self, timeout_s: float) -> None:
        self._timeout_s = timeout_s
        self._seen: dict[Address, float] = {}
        self.targets: tuple[Address, ...] = ()
        self._check_s = math.inf

    def addresses(self) -> tuple[Address, ...]:
        """The registered addresses."""
        return tuple(self._seen)

    def connect(self, address: Address, now_s: float) -> None:
        """Register ``address`` (NAT_CONNECT)."""
        self._seen[address] = now_s
        self._changed()

    def heard(self, address: Address, now_s: float) -> None:
        """A keep-alive: a registered client is still there."""
        if address in self._seen:
            self._seen[address] = now_s

    def disconnect(self, address: Address) -> None:
        """Forget ``address`` (NAT_DISCONNECT)."""
        if self._seen.pop(address, None) is not None:
            self._changed()

    def expire(self, now_s: float) -> None:
        """Drop the clients silent for longer than the timeout (cheap until one may be)."""
        if now_s < self._check_s:
            return
        for address in [a for a, seen in self._seen.items() if now_s - seen > self._timeout_s]:
            logger.info("unicast client %s timed out", address)
            del self._seen[address]
        self._changed()

    def _changed(self) -> None:
        self.targets = tuple(self._seen)
        seen = self._seen.values()
        self._check_s = min(seen) + self._timeout_s if seen else math.inf
