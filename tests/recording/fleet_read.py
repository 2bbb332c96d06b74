"""A fleet recording read back with Rerun's own reader: every entity's timed rows."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pyarrow as pa
import rerun.chunk

__all__ = ["FleetFile", "blueprint_views", "read_fleet"]


@dataclass
class FleetFile:
    """rows: timed rows per entity; columns: each timed entity's columns, concatenated
    (``name -> list``, in file order); static: the entities with static data."""

    rows: dict[str, int] = field(default_factory=dict)
    columns: dict[str, dict[str, list[Any]]] = field(default_factory=dict)
    static: set[str] = field(default_factory=set)


def read_fleet(path: Path) -> FleetFile:
    """Every chunk of ``path``, counted per entity (the blueprint is a store of its own)."""
    out = FleetFile()
    for chunk in rerun.chunk.RrdReader(path).stream():
        entity = str(chunk.entity_path).lstrip("/")
        if not chunk.timeline_names:
            out.static.add(entity)
            continue
        batch = chunk.to_record_batch()
        out.rows[entity] = out.rows.get(entity, 0) + batch.num_rows
        cols = out.columns.setdefault(entity, {})
        for name in batch.schema.names:
            column = batch.column(name)
            if pa.types.is_duration(column.type):  # as ns, not timedelta
                column = column.cast(pa.int64())
            cols.setdefault(name, []).extend(column.to_pylist())
    return out


def blueprint_views(path: Path) -> list[int]:
    """How many views each layout (blueprint store) in ``path`` holds."""
    reader = rerun.chunk.RrdReader(path)
    counts = []
    for store in reader.blueprints():
        paths = {str(chunk.entity_path) for chunk in reader.stream(store=store)}
        counts.append(sum(1 for p in paths if p.startswith("/view/") and p.count("/") == 2))
    return sorted(counts)
