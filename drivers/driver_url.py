"""A driver's URL, parsed: ``scheme://host:port/path?key=value&...`` (``kobuki:///dev/kobuki``,
``natnet://192.168.1.10?body=1``, ``odometry:``, ``plant:``).

The scheme picks the driver (``drivers.registry``); what the rest means is the driver's.
A DriverUrl is the text itself (a ``str``, so it is written, compared and recorded as the
URL) with its parts as read-only attributes.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any
from urllib.parse import parse_qsl, unquote, urlsplit

from drivers.options import DriverOptionError, require

__all__ = ["DriverUrl"]

_SCHEME = re.compile(r"[a-z][a-z0-9+.-]*")


class DriverUrl(str):
    """scheme; host, port: the authority (port None if absent); path: unquoted (a device
    for ``kobuki:``); query: the ``?key=value`` pairs, each key once; key: where the URL
    was written (``drivers.base``), named by every error about it. Immutable."""

    scheme: str
    key: str
    host: str
    port: int | None
    path: str
    query: Mapping[str, str]

    def __new__(cls, text: str, key: str = "url", **parts: Any) -> DriverUrl:
        url = super().__new__(cls, text)
        for name, value in {"key": key, **parts}.items():
            object.__setattr__(url, name, value)
        return url

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"DriverUrl is immutable: cannot set {name}")

    def __reduce__(self) -> tuple[Any, ...]:
        return (DriverUrl.parse, (str(self), self.key))

    @property
    def text(self) -> str:
        """The URL as written."""
        return str(self)

    @classmethod
    def parse(cls, text: str, key: str = "url") -> DriverUrl:
        """Parse ``text`` (DriverOptionError naming ``key`` if it is not a driver URL)."""
        require(
            isinstance(text, str) and ":" in text,
            key,
            f"must be a driver URL like 'plant:' or 'kobuki:///dev/kobuki', got {text!r}",
        )
        scheme = text.split(":", 1)[0].lower()
        require(bool(_SCHEME.fullmatch(scheme)), key, f"{text!r} has no valid scheme")
        parts = urlsplit(text)
        try:
            port = parts.port
            pairs = parse_qsl(parts.query, keep_blank_values=True, strict_parsing=bool(parts.query))
        except ValueError as exc:
            raise DriverOptionError(f"{key}: {text!r}: {exc}") from None
        query: dict[str, str] = {}
        for name, value in pairs:
            require(name not in query, key, f"{text!r} gives {name!r} twice")
            query[name] = value
        return cls(str(text), key, scheme=scheme, host=parts.hostname or "", port=port,
                   path=unquote(parts.path), query=query)  # fmt: skip

    def only(self, *, query: tuple[str, ...] = (), authority: bool = False,
             path: bool = False) -> None:  # fmt: skip
        """Refuse what this driver's URL does not take (naming what it does)."""
        key = self.key
        for name in self.query:
            known = ", ".join(query) if query else "none"
            require(
                name in query, key, f"{self.text!r}: unknown parameter {name!r} (known: {known})"
            )
        require(authority or not (self.host or self.port), key,
                f"{self.text!r}: {self.scheme}: takes no host")  # fmt: skip
        require(path or not self.path, key, f"{self.text!r}: {self.scheme}: takes no path")

    def error(self, message: str) -> DriverOptionError:
        """An error about this URL: ``key: 'url': message``."""
        return DriverOptionError(f"{self.key}: {self.text!r}: {message}")
