"""Gain tables: interpolation accuracy off the grid, the file format and its failure modes."""

from __future__ import annotations

import json
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest

from gains import GainTable, TableError, load_table, save_table
from gains.riccati import dense_gain


def test_contract_attributes(table_file: Path) -> None:
    table = load_table(table_file)
    assert table.times.shape == (2701,) and table.gains.shape == (2701, 2, 3)
    assert table.duration == 27.0
    assert table.gain_at(13.5).shape == (2, 3)
    x, u = table.nominal_at(0.0)
    np.testing.assert_allclose(x, [0.5, 0.0, np.pi / 2])
    np.testing.assert_allclose(u, [0.5 * 2 * np.pi / 9, 2 * np.pi / 9])


def test_round_trip_is_exact(default_table: GainTable, table_file: Path) -> None:
    loaded = load_table(table_file)
    for name in ("times", "gains", "gains_dot", "p", "p_dot"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(default_table, name))
    assert loaded.meta["solver"]["rtol"] == 1e-10


def test_gain_at_on_and_off_grid_agrees_with_tighter_solve(table_file: Path) -> None:
    table = load_table(table_file)
    truth = dense_gain(table.reference, table.weights, duration_s=table.duration)
    rng = np.random.default_rng(11)
    off_grid = rng.uniform(0.0, table.duration, 10_000)
    times = np.concatenate([table.times, off_grid, [0.0, table.duration]])
    got = np.array([table.gain_at(float(t)) for t in times])
    assert np.abs(got - truth(times)).max() < 1e-6
    on_grid = np.array([table.gain_at(float(t)) for t in table.times])
    np.testing.assert_allclose(on_grid, table.gains, rtol=0, atol=1e-14)


def test_gain_at_writes_into_out_and_rejects_outside_times(default_table: GainTable) -> None:
    out = np.zeros((2, 3))
    result = default_table.gain_at(1.234, out)
    assert result is out and out.any()
    for bad in (-0.01, 27.01, float("nan")):
        with pytest.raises(ValueError, match="outside"):
            default_table.gain_at(bad)


def _non_contiguous_outs() -> dict[str, np.ndarray]:
    big = np.zeros((4, 6))
    return {
        "strided": big[::2, ::2],
        "fortran": np.zeros((2, 3), order="F"),
        "transposed": np.zeros((3, 2)).T,
        "reversed": np.zeros((2, 3))[::-1, ::-1],
    }


@pytest.mark.parametrize("layout", list(_non_contiguous_outs()))
def test_gain_at_writes_into_non_contiguous_out(default_table: GainTable, layout: str) -> None:
    out = _non_contiguous_outs()[layout]
    assert not out.flags.c_contiguous
    for t in (0.0, 1.234, 13.5, default_table.duration):
        result = default_table.gain_at(t, out)
        assert result is out
        np.testing.assert_array_equal(out, default_table.gain_at(t))


def test_gain_at_refuses_an_out_of_another_shape(default_table: GainTable) -> None:
    with pytest.raises(ValueError, match=r"shape \(2, 3\)"):
        default_table.gain_at(1.0, np.zeros(6))


def rewrite(path: Path, **changes: object) -> None:
    """Rewrite one member of the npz archive."""
    with np.load(path) as npz:
        contents = {k: npz[k] for k in npz.files}
    contents.update(changes)
    with path.open("wb") as fh:
        np.savez(fh, **contents)


def test_wrong_version_is_refused(table_file: Path) -> None:
    with np.load(table_file) as npz:
        meta = json.loads(str(npz["meta"][()]))
    meta["version"] = 2
    rewrite(table_file, meta=np.array(json.dumps(meta)))
    with pytest.raises(TableError, match="format version 2 is not supported"):
        load_table(table_file)


def test_edited_array_fails_the_checksum(table_file: Path) -> None:
    with np.load(table_file) as npz:
        gains = npz["gains"].copy()
    gains[100, 0, 0] += 1e-9
    rewrite(table_file, gains=gains)
    with pytest.raises(TableError, match="checksum"):
        load_table(table_file)


def test_truncated_and_garbage_files(table_file: Path, tmp_path: Path) -> None:
    data = table_file.read_bytes()
    rng = np.random.default_rng(5)
    for cut in [0, 10, 100, len(data) // 2, len(data) - 1]:
        bad = tmp_path / f"cut{cut}.npz"
        bad.write_bytes(data[:cut])
        with pytest.raises(TableError):
            load_table(bad)
    # flipped bytes anywhere: an error or, if the byte was padding, the very same table
    reference = load_table(table_file)
    headers = [m.start() for m in re.finditer(rb"\x93NUMPY", data)]
    for i in range(600):
        mutated = bytearray(data)
        # half the flips land in the zip and .npy headers, where parsing (not the checksum) is hit
        where = int(rng.choice(headers)) + int(rng.integers(-40, 120)) if i % 2 else None
        for pos in ([where] * 3 if where is not None else rng.integers(0, len(data), size=3)):
            mutated[pos] ^= int(rng.integers(1, 256))
        bad = tmp_path / f"flip{i}.npz"
        bad.write_bytes(bytes(mutated))
        try:
            table = load_table(bad)
        except TableError:
            continue
        np.testing.assert_array_equal(table.gains, reference.gains)


def test_not_a_table(tmp_path: Path) -> None:
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(TableError, match="missing"):
        load_table(other)
    with pytest.raises(TableError, match="no such"):
        load_table(tmp_path / "absent.npz")
    text = tmp_path / "text.npz"
    text.write_text("hello")
    with pytest.raises(TableError, match="corrupt or truncated"):
        load_table(text)


def test_pickles_are_never_loaded(tmp_path: Path) -> None:
    path = tmp_path / "pickle.npz"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("meta.npy", b"\x93NUMPY\x01\x00v\x00{'descr': '|O', 'fortran_order': False, 'shape': (), }" + b" " * 40 + b"\n")
    with pytest.raises(TableError):
        load_table(path)


def test_save_is_atomic(default_table: GainTable, tmp_path: Path) -> None:
    path = tmp_path / "sub" / "t.npz"
    save_table(default_table, path)
    assert path.exists() and not path.with_name("t.npz.tmp").exists()
