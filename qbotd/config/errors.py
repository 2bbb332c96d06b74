"""The configuration's error and its one check helper, shared by every section module."""

from __future__ import annotations

__all__ = ["ConfigError", "require"]


class ConfigError(ValueError):
    """A configuration file or value is invalid; the message names the key."""


def require(ok: bool, key: str, why: str) -> None:
    """Raise ConfigError("key: why") unless ok."""
    if not ok:
        raise ConfigError(f"{key}: {why}")
