"""Daemon configuration: one TOML file loaded into frozen dataclasses and validated.

    from qbotd.config import Config, ConfigError, load_config, parse_config

The loader (``qbotd.config.loader``) assembles the sections defined beside it; this package
exports exactly the loader's public names.
"""

from qbotd.config import loader as _loader
from qbotd.config.loader import *  # noqa: F403  (the loader's __all__, kept in one place)

__all__ = _loader.__all__
