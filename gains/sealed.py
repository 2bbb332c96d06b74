"""A sealed NumPy archive: JSON metadata, float64 arrays, and a SHA-256 over both.

Gain tables and gain networks are both stored this way: an uncompressed ``.npz`` with a
0-d unicode ``meta`` (JSON with ``format`` and ``version``), little-endian float64 arrays,
and ``sha256``, the hex digest of the meta JSON and then each array's bytes in the order
the format lists them. Writing is atomic (a temporary file renamed into place); reading
refuses anything damaged with the caller's error type, never returning partial data.
"""

from __future__ import annotations

import hashlib
import json
import struct
import tokenize
import zipfile
import zlib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gains.errors import GainsError
from gains.reference import FloatArray

__all__ = ["read_sealed", "write_sealed"]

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


def _digest(meta_json: str, arrays: dict[str, FloatArray], order: Sequence[str]) -> str:
    h = hashlib.sha256(meta_json.encode())
    for name in order:
        h.update(np.ascontiguousarray(arrays[name], dtype="<f8").tobytes())
    return h.hexdigest()


def write_sealed(path: Path, meta: dict[str, Any], arrays: dict[str, FloatArray]) -> None:
    """Write ``meta`` and ``arrays`` (digested in their dict order) to ``path`` atomically."""
    meta_json = json.dumps(meta, sort_keys=True)
    data = {name: np.asarray(a, dtype="<f8") for name, a in arrays.items()}
    payload: dict[str, Any] = {
        "meta": np.array(meta_json),
        "sha256": np.array(_digest(meta_json, data, list(data))),
        **data,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("wb") as fh:
        np.savez(fh, **payload)
    tmp.replace(path)


def read_sealed(
    path: Path,
    *,
    what: str,
    format_name: str,
    version: int,
    arrays: Sequence[str],
    error: type[GainsError],
    rebuild_hint: str,
    check_meta: Callable[[dict[str, Any]], str | None] | None = None,
) -> tuple[dict[str, Any], dict[str, FloatArray]]:
    """Read and check a sealed archive: members, format, version, dtypes and the checksum.

    what: the kind of file for messages ("gain table"); arrays: the array members in
    digest order; error: the GainsError subclass to raise; rebuild_hint: the command that
    makes a fresh file, quoted when the version does not match; check_meta: a further
    check of the metadata, run before the checksum, returning a problem or None.
    """
    try:
        with np.load(path, allow_pickle=False) as npz:
            contents = {name: npz[name] for name in npz.files}
    except FileNotFoundError:
        raise error(f"{path}: no such {what} file") from None
    except _UNREADABLE as exc:
        raise error(f"{path}: not a readable {what} file (corrupt or truncated): {exc}") from exc
    missing = ({"meta", "sha256"} | set(arrays)) - set(contents)
    if missing:
        raise error(f"{path}: not a {what} file, missing {sorted(missing)}")
    try:
        meta_json = str(contents["meta"][()])
        meta = json.loads(meta_json)
        if not isinstance(meta, dict):
            raise TypeError(f"metadata is a {type(meta).__name__}, not an object")
    except (ValueError, TypeError) as exc:
        raise error(f"{path}: unreadable metadata: {exc}") from exc
    if meta.get("format") != format_name:
        raise error(f"{path}: format is {meta.get('format')!r}, expected {format_name!r}")
    if meta.get("version") != version:
        raise error(
            f"{path}: format version {meta.get('version')!r} is not supported "
            f"(this qbotd reads version {version}); {rebuild_hint}"
        )
    problem = None if check_meta is None else check_meta(meta)
    if problem is not None:
        raise error(f"{path}: {problem}")
    data: dict[str, FloatArray] = {}
    for name in arrays:
        a = contents[name]
        if a.dtype != np.dtype("<f8"):
            raise error(f"{path}: array {name!r} has dtype {a.dtype}, expected <f8")
        data[name] = np.array(a, dtype=np.float64)
    if str(contents["sha256"][()]) != _digest(meta_json, data, arrays):
        raise error(f"{path}: checksum mismatch: the file is corrupt")
    return meta, data
