"""Where gain tables come from: a path, or ``builtin:NAME`` for a table shipped in gains/tables."""

from __future__ import annotations

from pathlib import Path

import gains
from gains import GainTable, load_table

__all__ = ["BUILTIN_PREFIX", "builtin_names", "open_table", "resolve_table"]

BUILTIN_PREFIX = "builtin:"
_TABLES = Path(gains.__file__).resolve().parent / "tables"


def builtin_names() -> list[str]:
    """Names of the shipped tables (``builtin:<name>``)."""
    return sorted(
        p.name.removesuffix(".npz") for p in _TABLES.glob("*.npz") if ".nn." not in p.name
    )


def resolve_table(spec: str, base_dir: Path | str = ".") -> Path:
    """The file a table spec names; relative paths are taken from ``base_dir``."""
    if spec.startswith(BUILTIN_PREFIX):
        return _TABLES / f"{spec.removeprefix(BUILTIN_PREFIX)}.npz"
    path = Path(spec).expanduser()
    return path if path.is_absolute() else Path(base_dir) / path


def open_table(spec: str, base_dir: Path | str = ".") -> GainTable:
    """Load and validate the table a spec names (raises gains.TableError)."""
    return load_table(resolve_table(spec, base_dir))
