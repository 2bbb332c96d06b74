"""Daemon configuration: one TOML file loaded into frozen dataclasses and validated.

    from qbotd.config import Config, ConfigError, load_config, parse_config

The loader (``qbotd.config.loader``) assembles the sections defined beside it; this package
exports exactly the loader's public names. They load on first use, so a module that needs
only one of the package's small modules (``qbotd.config.words``, as the telemetry does)
does not pay for the loader, the drivers' option checks and the gains it imports
(``qbotctl --help`` takes 0.19-0.24 s, against 0.60-0.80 s when the package loaded it all).
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from qbotd.config.loader import *  # noqa: F403  (the loader's __all__, kept in one place)


def _loader() -> Any:
    # import_module, not ``from qbotd.config import loader``: that would ask this module's
    # __getattr__ for "loader" before the submodule is imported.
    loader = importlib.import_module("qbotd.config.loader")
    globals().update({name: getattr(loader, name) for name in loader.__all__})
    return loader


def __getattr__(name: str) -> Any:
    # ``from qbotd.config import words`` asks for the submodule here first; it must fall
    # through to importing it (loading the loader then would import it half-initialised).
    if not name.startswith("__") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        raise AttributeError(name)
    loader = _loader()
    if name == "__all__" or name in loader.__all__:
        return getattr(loader, name)
    raise AttributeError(f"module 'qbotd.config' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_loader().__all__])
