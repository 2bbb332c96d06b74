"""A qbotd recording (.rrd) read back as tables: every per-tick series, the events, the run's
metadata.

Generic over the entity paths: every entity logged on the ``tick`` and ``trajectory_time``
timelines becomes columns, one row per tick (the union of the ticks of all entities, in
tick order; a value an entity lacks at a tick is null). A column is named after its entity
and component: ``error/ex`` (one scalar a row), ``pose_measured/x`` (several scalars, named
by the entity's static ``SeriesLines`` names, else ``/0``, ``/1``...), ``xy/actual/x``
(positions), ``xy/robot/dx`` (vectors), ``xy/actual/run_mode`` (named values as they are,
``xy/actual/run_state/0`` .. ``/3`` when a row holds several). A
series added to the recorder appears here without a change.

    ReadError (ValueError): the file is missing, cut short, not a Rerun recording, not a
    qbotd one, or holds no ticks; the message is one line (the CLIs exit 2 on it).
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np
import pyarrow as pa

__all__ = ["ReadError", "RecordingTables", "read_tables"]

_NS: Final = 1e-9
_TIMELINES: Final = ("tick", "trajectory_time")
# the entity every qbotd recording with ticks has
_REQUIRED: Final = "/u/v"
_SUFFIXES: Final = {"Points2D:positions": ("x", "y"), "Arrows2D:vectors": ("dx", "dy"),
                    "Arrows2D:origins": ("x0", "y0")}  # fmt: skip


class ReadError(ValueError):
    """A recording cannot be read; the message says why, in one line."""


@dataclass(frozen=True)
class RecordingTables:
    """ticks: ``tick`` (int64), ``trajectory_time_s`` (the timeline, s), then one column per
    series value (see the module); events: ``t_s``, ``level``, ``kind``, ``detail``; meta:
    the ``run/meta`` document (None in recordings older than it); static: the static
    values by entity and component (the reference path, the series' names)."""

    path: Path
    ticks: pa.Table
    events: pa.Table
    meta: dict[str, Any] | None
    static: dict[str, dict[str, Any]]


def _chunks(path: Path) -> list[Any]:
    import rerun.chunk

    if not path.is_file():
        raise ReadError(f"{path}: no such recording")
    if path.stat().st_size == 0:
        raise ReadError(f"{path}: empty file, not a recording")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "no footer": checked below
            chunks = list(rerun.chunk.RrdReader(path).stream())
    except (RuntimeError, OSError, ValueError) as exc:
        why = (str(exc).splitlines() or [type(exc).__name__])[0]
        for noise in (f"Failed to read RRD file at {path}: ", "Failed to decode frame: "):
            why = why.replace(noise, "")
        if "Not an RRD file" in why or "too small" in why:
            raise ReadError(f"{path}: not a Rerun recording ({why})") from None
        raise ReadError(f"{path}: cut short or damaged ({why}); {_repair(path)}") from None
    from qbotd.recording.repair import has_footer

    if not has_footer(path):
        raise ReadError(f"{path}: cut short (no footer: the run did not end); {_repair(path)}")
    return chunks


def _repair(path: Path) -> str:
    return f"repair it first: python -m qbotd.recording repair {path}"


def _flat(arrays: list[Any]) -> tuple[Any, int]:
    """The list column's values flattened, and how many a row holds (-1: not constant)."""
    col = pa.chunked_array(arrays).combine_chunks()
    rows = len(col)
    if not _is_list(col.type):
        return col, 1
    lengths = col.value_lengths().to_numpy(zero_copy_only=False)
    while _is_list(col.type):
        col = col.flatten()
    constant = rows > 0 and (lengths == lengths[0]).all() and len(col) % rows == 0
    return col, (len(col) // rows if constant else -1)


def _is_list(kind: Any) -> bool:
    return bool(pa.types.is_list(kind) or pa.types.is_fixed_size_list(kind)
                or pa.types.is_large_list(kind))  # fmt: skip


def _names(entity: str, component: str, width: int, static: dict[str, dict[str, Any]]) -> list[str]:
    short = component.split(":", 1)[1] if ":" in component else component
    if component in _SUFFIXES and width == len(_SUFFIXES[component]):
        return [f"{entity}/{s}" for s in _SUFFIXES[component]]
    if component.startswith("Scalars:"):
        if width == 1:
            return [entity]
        names = static.get(entity, {}).get("SeriesLines:names")
        if isinstance(names, list) and len(names) == width:
            return [f"{entity}/{n}" for n in names]
        return [f"{entity}/{i}" for i in range(width)]
    if width == 1:
        return [f"{entity}/{short}"]
    return [f"{entity}/{short}/{i}" for i in range(width)]


def read_tables(path: Path | str) -> RecordingTables:
    """Read a qbotd recording; raises ReadError (one line) when it cannot."""
    path = Path(path)
    chunks = _chunks(path)
    timed: dict[str, list[Any]] = {}
    static: dict[str, dict[str, Any]] = {}
    events: list[Any] = []
    for chunk in chunks:
        entity = str(chunk.entity_path).lstrip("/")
        batch = chunk.to_record_batch()
        names = set(chunk.timeline_names)
        if set(_TIMELINES) <= names:
            timed.setdefault(entity, []).append(batch)
        elif entity == "events" and "trajectory_time" in names:
            events.append(batch)
        elif not names:
            for name in batch.schema.names:
                if ":" in name or batch.schema.field(name).metadata.get(b"rerun:kind") == b"data":
                    value = batch.column(name).to_pylist()[-1]
                    static.setdefault(entity, {})[name] = value
    if entity_of(_REQUIRED) not in timed:
        if "xy/reference" in static:
            raise ReadError(f"{path}: the recording holds no ticks (the run ended at once)")
        raise ReadError(f"{path}: not a qbotd recording (no {_REQUIRED} series)")
    meta = _meta(static)
    return RecordingTables(path, _tick_table(timed, static), _event_table(events), meta, static)


def entity_of(path: str) -> str:
    """An entity path without its leading slash."""
    return path.lstrip("/")


def _meta(static: dict[str, dict[str, Any]]) -> dict[str, Any] | None:
    text = static.get("run/meta", {}).get("TextDocument:text")
    if isinstance(text, list):
        text = text[0] if text else None
    if not isinstance(text, str):
        return None
    try:
        meta = json.loads(text)
    except ValueError:
        return None
    return meta if isinstance(meta, dict) else None


def _tick_table(timed: dict[str, list[Any]], static: dict[str, dict[str, Any]]) -> pa.Table:
    per_entity: dict[str, tuple[np.ndarray, np.ndarray, list[Any]]] = {}
    for entity, batches in timed.items():
        ticks = np.concatenate([b.column("tick").to_numpy() for b in batches])
        times = np.concatenate(
            [b.column("trajectory_time").cast(pa.int64()).to_numpy() for b in batches]
        )
        per_entity[entity] = (ticks, times, batches)
    all_ticks = np.unique(np.concatenate([t for t, _, _ in per_entity.values()]))
    n = len(all_ticks)
    t_ns = np.zeros(n, dtype=np.int64)
    columns: dict[str, Any] = {}
    for entity in sorted(per_entity):
        ticks, times, batches = per_entity[entity]
        order = np.argsort(ticks, kind="stable")
        ticks, order_unique = np.unique(ticks[order], return_index=True)
        rows = order[order_unique]  # the first value logged at each tick
        at = np.searchsorted(all_ticks, ticks)
        t_ns[at] = times[rows]
        data = [name for name in batches[0].schema.names
                if name not in _TIMELINES and not name.startswith("rerun.")]  # fmt: skip
        for component in data:
            flat, width = _flat([b.column(component) for b in batches])
            if width < 1:
                continue  # rows of varying length: no column shape
            values = flat.to_numpy(zero_copy_only=False).reshape(-1, width)[rows]
            for i, name in enumerate(_names(entity, component, width, static)):
                columns[name] = _placed(values[:, i], at, n)
    head = {"tick": pa.array(all_ticks, pa.int64()), "trajectory_time_s": pa.array(t_ns * _NS)}
    return pa.table({**head, **columns})


def _placed(values: np.ndarray, at: np.ndarray, n: int) -> Any:
    """``values`` at rows ``at`` of an n-row column, null elsewhere."""
    if len(at) == n:
        return pa.array(values)
    mask = np.ones(n, dtype=bool)
    mask[at] = False
    full = np.zeros(n, dtype=values.dtype) if values.dtype != object else np.full(n, None)
    full[at] = values
    return pa.array(full, mask=mask)


def _event_table(batches: list[Any]) -> pa.Table:
    t_s: list[float] = []
    levels: list[str] = []
    kinds: list[str] = []
    details: list[str] = []
    for b in batches:
        times = b.column("trajectory_time").cast(pa.int64()).to_numpy() * _NS
        texts = b.column("TextLog:text").to_pylist() if "TextLog:text" in b.schema.names else []
        lv = b.column("TextLog:level").to_pylist() if "TextLog:level" in b.schema.names else []
        for i, text in enumerate(texts):
            line = (text or [""])[0]
            kind, _, detail = line.partition("] ")
            ok = line.startswith("[") and _
            t_s.append(float(times[i]))
            levels.append(((lv[i] or [""])[0] if i < len(lv) else "") or "")
            kinds.append(kind[1:] if ok else "")
            details.append(detail if ok else line)
    order = np.argsort(np.asarray(t_s), kind="stable")
    return pa.table({
        "t_s": pa.array(np.asarray(t_s, dtype=np.float64)[order]),
        "level": pa.array([levels[i] for i in order], pa.string()),
        "kind": pa.array([kinds[i] for i in order], pa.string()),
        "detail": pa.array([details[i] for i in order], pa.string()),
    })  # fmt: skip
