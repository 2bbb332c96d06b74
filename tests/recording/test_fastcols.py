"""The recorder's columns built straight from arrays equal rerun's archetype helpers' columns.

Equal means the same descriptor, the same arrow type and the same serialized bytes (NaN
included), for every kind ``qbotd.recording.fastcols`` builds and for several batch lengths:
a rerun upgrade that changed what a helper builds fails here, not in a recording.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pyarrow as pa
import pytest
import rerun as rr

from qbotd.recording import fastcols


def _bytes(array: pa.Array) -> bytes:
    return bytes(pa.record_batch([array], names=["c"]).serialize().to_pybytes())


def _assert_same(ours: Any, theirs: Any) -> None:
    ours, theirs = list(ours), list(theirs)
    assert [str(c.component_descriptor()) for c in ours] == [
        str(c.component_descriptor()) for c in theirs
    ]
    for mine, ref in zip(ours, theirs, strict=True):
        assert mine.component_descriptor() == ref.component_descriptor()
        assert mine.as_arrow_array().type == ref.as_arrow_array().type
        assert _bytes(mine.as_arrow_array()) == _bytes(ref.as_arrow_array())


@pytest.fixture(params=[1, 7, 50, 1024])
def rows(request: pytest.FixtureRequest) -> int:
    return int(request.param)


def test_scalars_one_a_row_and_three_a_row(rows: int) -> None:
    rng = np.random.default_rng(rows)
    one, three = rng.random(rows), rng.random((rows, 3))
    one[0] = three[0, 1] = np.nan  # NaN reaches the file as NaN
    _assert_same([fastcols.scalars(one)], rr.Scalars.columns(scalars=one))
    _assert_same([fastcols.scalars(three)], rr.Scalars.columns(scalars=three))


def test_a_strided_column_is_taken_as_its_values(rows: int) -> None:
    table = np.random.default_rng(0).random((rows, 22))
    _assert_same([fastcols.scalars(table[:, 5])], rr.Scalars.columns(scalars=table[:, 5]))
    _assert_same([fastcols.scalars(table[:, 19:22])], rr.Scalars.columns(scalars=table[:, 19:22]))


def test_points_and_arrows(rows: int) -> None:
    rng = np.random.default_rng(rows + 1)
    xy, heading = rng.random((rows, 2)), rng.random((rows, 2)) - 0.5
    _assert_same([fastcols.points2d(xy)], rr.Points2D.columns(positions=xy))
    _assert_same(fastcols.arrows2d(xy, heading), rr.Arrows2D.columns(origins=xy, vectors=heading))


def test_any_values(rows: int) -> None:
    values = np.random.default_rng(rows + 2).random((rows, 3))
    state = pa.FixedSizeListArray.from_arrays(pa.array(values.ravel()), 3)
    codes = (np.arange(rows) % 256).astype(np.uint8)
    _assert_same(
        fastcols.any_values(run_state=state, run_mode=pa.array(codes)),
        rr.AnyValues.columns(run_state=state, run_mode=codes),
    )


def test_the_fleets_any_values(rows: int) -> None:
    seq = np.arange(rows, dtype=np.int64) + 2**40
    mode = [("running", "idle", "fault")[i % 3] for i in range(rows)]
    _assert_same(
        fastcols.any_values(seq=pa.array(seq, pa.int64()), mode=pa.array(mode)),
        rr.AnyValues.columns(seq=seq, mode=mode),
    )
