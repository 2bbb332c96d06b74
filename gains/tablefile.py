"""The gain-table file: an uncompressed NumPy ``.npz`` with a JSON self-description.

Layout (format ``qbotd-gain-table``, version 1; documented in gains/README.md):

- ``meta``: a 0-d unicode array holding JSON: format, version, reference kind and params,
  weights Q R F, dt_s, duration_s, limits, solver (method, rtol, atol), command, producer.
- ``times`` (N,), ``gains`` (N,2,3), ``gains_dot`` (N,2,3), ``p`` (N,3,3), ``p_dot`` (N,3,3):
  float64, little-endian, increasing time (index k is t = k dt).
- ``sha256``: hex digest of ``meta`` and every array's bytes in that order.

Loading checks every one of these; a corrupt, truncated or other-version file raises
TableError and never yields a table.
"""

from __future__ import annotations

import hashlib
import json
import struct
import tokenize
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from gains.errors import GainsError, TableError
from gains.reference import FloatArray
from gains.table import GainTable
from gains.trajectories import make_reference
from gains.weights import Weights

__all__ = ["FORMAT", "VERSION", "load_table", "save_table"]

FORMAT = "qbotd-gain-table"
# What numpy's npz/npy readers raise on damaged bytes (the .npy header is parsed as Python
# literal syntax, so a flipped byte there can surface as a tokenizer or syntax error).
_UNREADABLE = (
    OSError,
    ValueError,
    EOFError,
    KeyError,
    SyntaxError,
    NotImplementedError,
    MemoryError,
    struct.error,
    tokenize.TokenError,
    zipfile.BadZipFile,
    zlib.error,
)
VERSION = 1
_ARRAYS = {
    "times": (None,),
    "gains": (None, 2, 3),
    "gains_dot": (None, 2, 3),
    "p": (None, 3, 3),
    "p_dot": (None, 3, 3),
}


def _digest(meta_json: str, arrays: dict[str, FloatArray]) -> str:
    h = hashlib.sha256(meta_json.encode())
    for name in _ARRAYS:
        h.update(np.ascontiguousarray(arrays[name], dtype="<f8").tobytes())
    return h.hexdigest()


def save_table(table: GainTable, path: Path) -> None:
    """Write ``table`` to ``path`` atomically (a temporary file renamed into place)."""
    meta = {"format": FORMAT, "version": VERSION, "producer": "qbotd gains", **table.meta}
    meta_json = json.dumps(meta, sort_keys=True)
    arrays = {name: np.asarray(getattr(table, name), dtype="<f8") for name in _ARRAYS}
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("wb") as fh:
        payload: dict[str, Any] = {
            "meta": np.array(meta_json),
            "sha256": np.array(_digest(meta_json, arrays)),
            **arrays,
        }
        np.savez(fh, **payload)
    tmp.replace(path)


def load_table(path: str | Path) -> GainTable:
    """Read and fully validate a gain-table file."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as npz:
            contents = {name: npz[name] for name in npz.files}
    except FileNotFoundError:
        raise TableError(f"{path}: no such gain-table file") from None
    except _UNREADABLE as exc:
        raise TableError(
            f"{path}: not a readable gain-table file (corrupt or truncated): {exc}"
        ) from exc
    missing = ({"meta", "sha256"} | set(_ARRAYS)) - set(contents)
    if missing:
        raise TableError(f"{path}: not a gain table, missing {sorted(missing)}")
    try:
        meta_json = str(contents["meta"][()])
        meta: dict[str, Any] = json.loads(meta_json)
    except (ValueError, TypeError) as exc:
        raise TableError(f"{path}: unreadable metadata: {exc}") from exc
    if meta.get("format") != FORMAT:
        raise TableError(f"{path}: format is {meta.get('format')!r}, expected {FORMAT!r}")
    if meta.get("version") != VERSION:
        raise TableError(
            f"{path}: format version {meta.get('version')!r} is not supported "
            f"(this qbotd reads version {VERSION}); rebuild the table with `python -m gains build`"
        )
    arrays: dict[str, FloatArray] = {}
    for name, shape in _ARRAYS.items():
        a = contents[name]
        if a.dtype != np.dtype("<f8") or a.ndim != len(shape) or a.shape[1:] != shape[1:]:
            raise TableError(f"{path}: array {name!r} has dtype {a.dtype} shape {a.shape}")
        arrays[name] = np.array(a, dtype=np.float64)
    if str(contents["sha256"][()]) != _digest(meta_json, arrays):
        raise TableError(f"{path}: checksum mismatch: the file is corrupt")
    return _assemble(path, meta, arrays)


def _assemble(path: Path, meta: dict[str, Any], arrays: dict[str, FloatArray]) -> GainTable:
    times = arrays["times"]
    n = len(times)
    if n < 2 or any(len(a) != n for a in arrays.values()):
        raise TableError(f"{path}: arrays disagree in length or hold fewer than 2 samples")
    if not all(np.isfinite(a).all() for a in arrays.values()):
        raise TableError(f"{path}: non-finite values in the table")
    try:
        dt_s = float(meta["dt_s"])
        if not np.allclose(times, np.arange(n) * dt_s, rtol=0.0, atol=1e-9 * max(1.0, times[-1])):
            raise TableError(f"{path}: times are not the grid k * {dt_s} s")
        reference = make_reference(meta["reference"]["kind"], meta["reference"]["params"])
        w = meta["weights"]
        weights = Weights(np.array(w["Q"]), np.array(w["R"]), np.array(w["F"]))
    except GainsError as exc:
        raise TableError(f"{path}: {exc}") from exc
    except (KeyError, TypeError, ValueError) as exc:
        raise TableError(f"{path}: incomplete metadata: {exc}") from exc
    return GainTable(
        times=times,
        gains=arrays["gains"],
        gains_dot=arrays["gains_dot"],
        p=arrays["p"],
        p_dot=arrays["p_dot"],
        reference=reference,
        weights=weights,
        meta=meta,
    )
