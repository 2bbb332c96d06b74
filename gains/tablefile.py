"""The gain-table file: an uncompressed NumPy ``.npz`` with a JSON self-description.

Layout (format ``qbotd-gain-table``, version 1; documented in gains/README.md):

- ``meta``: a 0-d unicode array holding JSON: format, version, reference kind and params,
  weights Q R F, dt_s, duration_s, limits, solver (method, rtol, atol), command, producer.
- ``times`` (N,), ``gains`` (N,2,3), ``gains_dot`` (N,2,3), ``p`` (N,3,3), ``p_dot`` (N,3,3):
  float64, little-endian, increasing time (index k is t = k dt).
- ``sha256``: hex digest of ``meta`` and every array's bytes in that order.

Loading checks every one of these, and the physical bounds of ``gains.tablecheck`` (an
intact file may still be absurd); a corrupt, truncated, other-version or absurd file
raises TableError naming the field and never yields a table.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from gains.errors import GainsError, TableError
from gains.reference import FloatArray
from gains.sealed import read_sealed, write_sealed
from gains.table import GainTable
from gains.tablecheck import check_arrays, check_metadata
from gains.trajectories import make_reference
from gains.weights import Weights

__all__ = ["FORMAT", "VERSION", "load_table", "save_table"]

FORMAT = "qbotd-gain-table"
VERSION = 1
_ARRAYS = {
    "times": (None,),
    "gains": (None, 2, 3),
    "gains_dot": (None, 2, 3),
    "p": (None, 3, 3),
    "p_dot": (None, 3, 3),
}


def save_table(table: GainTable, path: Path) -> None:
    """Write ``table`` to ``path`` atomically (a temporary file renamed into place)."""
    meta = {"format": FORMAT, "version": VERSION, "producer": "qbotd gains", **table.meta}
    write_sealed(path, meta, {name: getattr(table, name) for name in _ARRAYS})


def load_table(path: str | Path) -> GainTable:
    """Read and fully validate a gain-table file."""
    path = Path(path)
    meta, arrays = read_sealed(
        path,
        what="gain-table",
        format_name=FORMAT,
        version=VERSION,
        arrays=list(_ARRAYS),
        error=TableError,
        rebuild_hint="rebuild the table with `python -m gains build`",
    )
    for name, shape in _ARRAYS.items():
        a = arrays[name]
        if a.ndim != len(shape) or a.shape[1:] != shape[1:]:
            raise TableError(f"{path}: array {name!r} has shape {a.shape}")
    return _assemble(path, meta, arrays)


def _assemble(path: Path, meta: dict[str, Any], arrays: dict[str, FloatArray]) -> GainTable:
    times = arrays["times"]
    n = len(times)
    if n < 2 or any(len(a) != n for a in arrays.values()):
        raise TableError(f"{path}: arrays disagree in length or hold fewer than 2 samples")
    for name, a in arrays.items():
        if not np.isfinite(a).all():
            k = int(np.argmax(~(np.isfinite(a.reshape(n, -1)).all(axis=1))))
            raise TableError(f"{path}: {name}: non-finite values (first at sample {k})")
    try:
        dt_s = float(meta["dt_s"])
        if not np.allclose(times, np.arange(n) * dt_s, rtol=0.0, atol=1e-9 * max(1.0, times[-1])):
            raise TableError(f"{path}: times are not the grid k * {dt_s} s")
        limits = check_metadata(meta, float(times[-1]))
        reference = make_reference(meta["reference"]["kind"], meta["reference"]["params"])
        w = meta["weights"]
        weights = Weights(np.array(w["Q"]), np.array(w["R"]), np.array(w["F"]))
        check_arrays(arrays, reference, weights, limits)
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
