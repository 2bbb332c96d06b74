"""What a NatNet client sends on its own, and when.

NAT_CONNECT until the server's info arrives (every ``connect_retry_s``), NAT_KEEPALIVE in
unicast (every ``keepalive_period_s``: Motive drops unicast clients that fall silent), and
NAT_REQUEST_MODELDEF when the models are wanted (at start, and when a frame says they
changed), at most once per ``MODEL_REQUEST_MIN_INTERVAL_S``.
"""

from __future__ import annotations

from typing import Final

from drivers.natnet.messages import ConnectForm, ConnectRequest, encode_connect, encode_packet
from drivers.natnet.protocol import MessageId

__all__ = ["CLIENT_NAME", "CLIENT_VERSION", "MODEL_REQUEST_MIN_INTERVAL_S", "Upkeep"]

CLIENT_NAME: Final = "qbotd"
CLIENT_VERSION: Final = (4, 2, 0, 0)
MODEL_REQUEST_MIN_INTERVAL_S: Final = 0.5


class Upkeep:
    """The schedule of the client's own requests; owned by its receive thread (other threads
    read the int counters only)."""

    def __init__(self, *, unicast: bool, keepalive_period_s: float, connect_retry_s: float):
        if not 0.0 < keepalive_period_s <= 1.0:
            raise ValueError(f"keepalive_period_s must be in (0, 1], got {keepalive_period_s}")
        self._unicast = unicast
        self._keepalive_period_s = keepalive_period_s
        self._connect_retry_s = connect_retry_s
        self._last_connect_s = -1e9
        self._last_keepalive_s = -1e9
        self._last_model_request_s = -1e9
        self.want_models = False
        self.connects = 0
        self.keepalives = 0
        self.model_requests = 0

    def due(self, now_s: float, *, have_server_info: bool) -> list[bytes]:
        """The packets to send to the server now."""
        out: list[bytes] = []
        if not have_server_info and now_s - self._last_connect_s >= self._connect_retry_s:
            request = ConnectRequest(
                ConnectForm.SENDER_OPTIONS, CLIENT_NAME, CLIENT_VERSION, CLIENT_VERSION
            )
            out.append(encode_connect(request))
            self._last_connect_s = now_s
            self.connects += 1
        if self._unicast and now_s - self._last_keepalive_s >= self._keepalive_period_s:
            out.append(encode_packet(MessageId.KEEP_ALIVE))
            self._last_keepalive_s = now_s
            self.keepalives += 1
        if (
            self.want_models
            and now_s - self._last_model_request_s >= MODEL_REQUEST_MIN_INTERVAL_S
        ):
            out.append(encode_packet(MessageId.REQUEST_MODEL_DEF))
            self._last_model_request_s = now_s
            self.want_models = False
            self.model_requests += 1
        return out
