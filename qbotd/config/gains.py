"""[gains]: where the law's K(t) comes from: the gain table (default) or its fitted networks.

The thesis replaced the sampled gains by six fitted networks (chapter 3); ``source =
"network"`` runs that approach in the loop on the same case, x*(t) and u*(t) still from
the table. ``network`` names the network file; empty (the default) means the table's
sibling ``<table>.nn.npz`` (for ``builtin:NAME``, ``gains/tables/NAME.nn.npz``), so a
table switch picks the new table's own networks. Loading is :mod:`qbotd.control.table_load`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Final

from qbotd.config import words
from qbotd.config.errors import require as _require
from qbotd.config.words import require_word, words_of

if TYPE_CHECKING:
    from qbotd.config.words import GainsSource
else:  # the loader coerces by runtime type (qbotd.config.words)
    GainsSource = str

__all__ = ["SOURCES", "GainsSection"]

SOURCES: Final = words_of(words.GainsSource)


@dataclass(frozen=True)
class GainsSection:
    """[gains]: source "table" (the Hermite table, default) or "network" (its networks);
    network: the network file (a path relative to the config file, or builtin:NAME), used
    only with source = "network"; "" for the table's sibling ``<table>.nn.npz``."""

    source: GainsSource = "table"
    network: str = ""

    def check(self, key: str) -> None:
        """Validate the values."""
        require_word(self.source, f"{key}.source", words.GainsSource)
        _require(
            self.network == "" or self.network.strip() != "",
            f"{key}.network",
            "must be a path, builtin:NAME or empty (the table's sibling .nn.npz)",
        )
