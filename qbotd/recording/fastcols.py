"""Rerun component columns built straight from numpy arrays: the recorder's per-batch path.

Rerun's archetype helpers (``rr.Scalars.columns`` and the like) check and convert their
input through the archetype's machinery: 40 to 240 us a call on the 2-core VM, and one
batch of ticks made 18 such calls, 15 of them for a single scalar column (README,
"Performance").
This module builds the same ``rr.ComponentColumn`` (the same descriptor, the same arrow
type, the same partitions) with one pyarrow call each, through rerun's public
``ComponentColumn`` constructor. The descriptor and the arrow type of each kind are taken
once from the archetype's own helper on a one-row input, so what reaches the file is what
the helper would have built; ``tests/recording/test_fastcols.py`` holds every kind equal to
its helper's column.
"""

from __future__ import annotations

import functools
from typing import Any, Final

import numpy as np
import pyarrow as pa
import rerun as rr

__all__ = ["any_values", "arrows2d", "points2d", "scalars"]

_ONE_XY: Final = np.zeros((1, 2))


class _Ready:
    """A component batch whose arrow array is already built (rerun's ComponentBatchLike)."""

    __slots__ = ("_array",)

    def __init__(self, array: pa.Array) -> None:
        self._array = array

    def as_arrow_array(self) -> pa.Array:
        return self._array


@functools.cache
def _kinds() -> dict[str, tuple[Any, pa.DataType]]:
    """Each kind's descriptor and arrow item type, from the helper's column of one row."""

    def kind(column: Any) -> tuple[Any, pa.DataType]:
        return column.component_descriptor(), column.as_arrow_array().type.value_type

    arrows = {
        str(c.component_descriptor()): kind(c)
        for c in rr.Arrows2D.columns(origins=_ONE_XY, vectors=_ONE_XY)
    }
    return {
        "scalars": kind(next(iter(rr.Scalars.columns(scalars=np.zeros(1))))),
        "points2d": kind(next(iter(rr.Points2D.columns(positions=_ONE_XY)))),
        "arrows2d_origins": arrows["Arrows2D:origins"],
        "arrows2d_vectors": arrows["Arrows2D:vectors"],
    }


def _offsets(rows: int, per_row: int = 1) -> np.ndarray:
    return np.arange(0, rows * per_row + 1, per_row, dtype=np.int32)


def _column(kind: str, values: pa.Array, rows: int, per_row: int = 1) -> rr.ComponentColumn:
    descriptor, _ = _kinds()[kind]
    return rr.ComponentColumn(descriptor, _Ready(values), offsets=_offsets(rows, per_row))


def _xy(kind: str, xy: np.ndarray) -> rr.ComponentColumn:
    """N x 2 floats as N rows of one 2-D vector each (float32, as rerun stores them)."""
    item = _kinds()[kind][1]
    flat = pa.array(np.ascontiguousarray(xy, dtype=np.float32).ravel(), pa.float32())
    return _column(kind, pa.FixedSizeListArray.from_arrays(flat, type=item), len(xy))


def scalars(values: np.ndarray) -> rr.ComponentColumn:
    """``rr.Scalars.columns(scalars=values)``: N floats (one a row) or N x k (k a row)."""
    per_row = 1 if values.ndim == 1 else values.shape[1]
    flat = pa.array(np.ascontiguousarray(values, dtype=np.float64).ravel(), pa.float64())
    return _column("scalars", flat, len(values), per_row)


def points2d(positions: np.ndarray) -> rr.ComponentColumn:
    """``rr.Points2D.columns(positions=positions)``, N x 2."""
    return _xy("points2d", positions)


def arrows2d(origins: np.ndarray, vectors: np.ndarray) -> list[rr.ComponentColumn]:
    """``rr.Arrows2D.columns(origins=origins, vectors=vectors)``, N x 2 each."""
    return [_xy("arrows2d_vectors", vectors), _xy("arrows2d_origins", origins)]


def any_values(**columns: pa.Array) -> list[rr.ComponentColumn]:
    """``rr.AnyValues.columns(**columns)`` for arrow arrays already of their final type,
    one value a row."""
    return [
        rr.ComponentColumn(_any_descriptor(name), _Ready(array), offsets=_offsets(len(array)))
        for name, array in columns.items()
    ]


@functools.cache
def _any_descriptor(name: str) -> Any:
    column = next(iter(rr.AnyValues.columns(**{name: pa.array([0], pa.uint8())})))
    return column.component_descriptor()
