"""The thesis's gain networks: six [1, 7, 7, 1] tanh networks, one per entry of K_lqr(t).

Each network maps normalised time x = 2 t / duration - 1 in [-1, 1] to a normalised gain
y through two tanh hidden layers of 7 neurons and a linear output; the gain entry is
k = center + scale / 2 * y, where center is the midpoint of the entry's range over the
table and scale its range, floored at ``RANGE_FLOOR_FRACTION`` of the table's largest
absolute gain so a (nearly) constant entry neither divides by zero nor gets a tolerance
far below anything that matters to the controller (:func:`entry_scales`).

One network's 78 parameters, in this order (the file's ``params`` rows use it too):
W1 (7), b1 (7), W2 (7 x 7, row i feeds hidden-2 neuron i), b2 (7), W3 (7), b3 (1).

The file (format ``qbotd-gain-network``, version 1) is an uncompressed ``.npz``:
``meta`` (JSON), ``params`` (6, 78), ``center`` (6,), ``scale`` (6,), all little-endian
float64, and ``sha256`` over meta and the arrays. A corrupt, truncated or other-version
file raises :class:`NetworkError`, never yields networks.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np

from gains.errors import GainsError
from gains.reference import FloatArray
from gains.sealed import read_sealed, write_sealed
from gains.table import GainTable

__all__ = [
    "ACCEPT_FRACTION",
    "ENTRY_NAMES",
    "FORMAT",
    "HIDDEN",
    "LAYERS",
    "N_PARAMS",
    "RANGE_FLOOR_FRACTION",
    "VERSION",
    "EntryScales",
    "NetworkError",
    "NetworkGains",
    "entry_scales",
    "forward",
    "jacobian",
    "load_network",
    "save_network",
    "table_identity",
]

FORMAT: Final = "qbotd-gain-network"
VERSION: Final = 1
HIDDEN: Final = 7
LAYERS: Final = (1, HIDDEN, HIDDEN, 1)
N_PARAMS: Final = 2 * HIDDEN + HIDDEN * HIDDEN + HIDDEN + HIDDEN + 1  # 78
ENTRY_NAMES: Final = ("K11", "K12", "K13", "K21", "K22", "K23")
RANGE_FLOOR_FRACTION: Final = 0.01
ACCEPT_FRACTION: Final = 0.01

# Slices of one network's parameter vector.
_W1 = slice(0, HIDDEN)
_B1 = slice(HIDDEN, 2 * HIDDEN)
_W2 = slice(2 * HIDDEN, 2 * HIDDEN + HIDDEN * HIDDEN)
_B2 = slice(_W2.stop, _W2.stop + HIDDEN)
_W3 = slice(_B2.stop, _B2.stop + HIDDEN)
_B3 = _W3.stop

# What numpy's npz reader and zipfile raise on corrupt or truncated input.
_ARRAYS: Final = ("params", "center", "scale")


class NetworkError(GainsError):
    """A gain-network file is corrupt, of another version, or does not match its table."""


@dataclass(frozen=True, slots=True)
class EntryScales:
    """Output normalisation per gain entry (6,): k = center + scale / 2 * y."""

    center: FloatArray
    scale: FloatArray
    range: FloatArray

    @property
    def tolerance(self) -> FloatArray:
        """The acceptance bound per entry: ACCEPT_FRACTION of its (floored) range."""
        return np.asarray(ACCEPT_FRACTION * self.scale)


def entry_scales(gains: FloatArray) -> EntryScales:
    """Center, floored range and raw range of each of the six entries of gains (N, 2, 3)."""
    flat = np.asarray(gains, dtype=np.float64).reshape(len(gains), 6)
    lo, hi = flat.min(axis=0), flat.max(axis=0)
    largest = float(np.abs(flat).max())
    floor = RANGE_FLOOR_FRACTION * largest if largest > 0.0 else 1.0
    return EntryScales(center=0.5 * (lo + hi), scale=np.maximum(hi - lo, floor), range=hi - lo)


def forward(params: FloatArray, x: FloatArray) -> FloatArray:
    """One network's normalised output y (M,) at normalised inputs x (M,)."""
    w2 = params[_W2].reshape(HIDDEN, HIDDEN)
    h1 = np.tanh(np.multiply.outer(x, params[_W1]) + params[_B1])
    h2 = np.tanh(h1 @ w2.T + params[_B2])
    return np.asarray(h2 @ params[_W3] + params[_B3])


def jacobian(params: FloatArray, x: FloatArray) -> FloatArray:
    """d y / d params (M, 78) of one network at x (M,), by back-propagation."""
    w2 = params[_W2].reshape(HIDDEN, HIDDEN)
    h1 = np.tanh(np.multiply.outer(x, params[_W1]) + params[_B1])
    h2 = np.tanh(h1 @ w2.T + params[_B2])
    d2 = (1.0 - h2 * h2) * params[_W3]  # dy / d(pre-activation 2)
    d1 = (d2 @ w2) * (1.0 - h1 * h1)  # dy / d(pre-activation 1)
    jac = np.empty((len(x), N_PARAMS))
    jac[:, _W1] = d1 * x[:, None]
    jac[:, _B1] = d1
    jac[:, _W2] = (d2[:, :, None] * h1[:, None, :]).reshape(len(x), HIDDEN * HIDDEN)
    jac[:, _B2] = d2
    jac[:, _W3] = h2
    jac[:, _B3] = 1.0
    return jac


def table_identity(table: GainTable) -> dict[str, Any]:
    """What a network must match to stand in for ``table``: reference, weights, horizon."""
    return {
        "reference": {"kind": table.reference.kind, "params": table.reference.params()},
        "weights": {
            "Q": table.weights.q.tolist(),
            "R": table.weights.r.tolist(),
            "F": table.weights.f.tolist(),
        },
        "duration_s": table.duration,
        "dt_s": table.dt_s,
    }


class NetworkGains:
    """Six fitted networks evaluated together: K_lqr(t) ~ network(t) for t in [0, duration].

    params (6, 78): one row per entry in ENTRY_NAMES order; center, scale (6,): output
    normalisation; meta: the file's self-description (source table, training record).
    """

    __slots__ = (
        "_b1",
        "_b2",
        "_b3",
        "_w1",
        "_w2",
        "_w3",
        "center",
        "duration_s",
        "meta",
        "params",
        "scale",
    )

    def __init__(
        self,
        *,
        params: FloatArray,
        center: FloatArray,
        scale: FloatArray,
        duration_s: float,
        meta: dict[str, Any],
    ) -> None:
        if params.shape != (6, N_PARAMS) or center.shape != (6,) or scale.shape != (6,):
            raise NetworkError(
                f"network arrays have shapes {params.shape}, {center.shape}, {scale.shape}; "
                f"expected (6, {N_PARAMS}), (6,), (6,)"
            )
        if not (math.isfinite(duration_s) and duration_s > 0.0):
            raise NetworkError(f"duration must be a finite number > 0, got {duration_s}")
        if not all(np.isfinite(a).all() for a in (params, center, scale)) or (scale <= 0).any():
            raise NetworkError("network parameters must be finite and every scale > 0")
        self.params, self.center, self.scale = params.copy(), center.copy(), scale.copy()
        for array in (self.params, self.center, self.scale):
            array.setflags(write=False)
        self.duration_s, self.meta = float(duration_s), meta
        # The six networks as one block-diagonal network of 42 hidden neurons per layer.
        n = 6 * HIDDEN
        self._w1 = params[:, _W1].reshape(n).copy()
        self._b1 = params[:, _B1].reshape(n).copy()
        self._w2 = np.zeros((n, n))
        self._w3 = np.zeros((6, n))
        for e in range(6):
            block = slice(e * HIDDEN, (e + 1) * HIDDEN)
            self._w2[block, block] = params[e, _W2].reshape(HIDDEN, HIDDEN)
            self._w3[e, block] = params[e, _W3] * (0.5 * scale[e])
        self._b2 = params[:, _B2].reshape(n).copy()
        self._b3 = params[:, _B3] * (0.5 * scale) + center

    @property
    def duration(self) -> float:
        """Horizon the networks were fitted over, seconds."""
        return self.duration_s

    def gain_at(self, t: float, out: FloatArray | None = None) -> FloatArray:
        """K_lqr(t) approximated, a (2, 3) array for t in [0, duration]; writes into ``out``."""
        if not 0.0 <= t <= self.duration_s:
            raise ValueError(f"t = {t} s is outside the networks' [0, {self.duration_s}] s")
        x = 2.0 * t / self.duration_s - 1.0
        h1 = np.tanh(self._w1 * x + self._b1)
        h2 = np.tanh(self._w2 @ h1 + self._b2)
        k = self._w3 @ h2
        k += self._b3
        if out is None:
            return k.reshape(2, 3)
        out[...] = k.reshape(2, 3)
        return out

    def evaluate(self, times_s: FloatArray) -> FloatArray:
        """K_lqr at many times (M,) at once, (M, 2, 3); times must lie in [0, duration]."""
        t = np.atleast_1d(np.asarray(times_s, dtype=np.float64))
        if not ((t >= 0.0) & (t <= self.duration_s)).all():
            raise ValueError(f"times must lie in the networks' [0, {self.duration_s}] s")
        x = 2.0 * t / self.duration_s - 1.0
        h1 = np.tanh(np.multiply.outer(x, self._w1) + self._b1)
        h2 = np.tanh(h1 @ self._w2.T + self._b2)
        return np.asarray(h2 @ self._w3.T + self._b3).reshape(len(t), 2, 3)

    def check_matches(self, table: GainTable) -> None:
        """Raise NetworkError unless these networks were fitted to a table like ``table``."""
        fitted = self.meta.get("table")
        wanted = json.loads(json.dumps(table_identity(table)))
        if fitted != wanted:
            raise NetworkError(
                f"the networks were fitted to another table: {fitted!r}, not {wanted!r}"
            )


def save_network(network: NetworkGains, path: Path) -> None:
    """Write ``network`` to ``path`` atomically (a temporary file renamed into place)."""
    meta = {
        **network.meta,
        "format": FORMAT,
        "version": VERSION,
        "producer": "qbotd gains",
        "layers": list(LAYERS),
        "activations": ["tanh", "tanh", "linear"],
        "entries": list(ENTRY_NAMES),
        "duration_s": network.duration_s,
        "input": "x = 2 t / duration_s - 1",
        "output": "k = center + scale / 2 * y",
        "param_layout": "W1(7) b1(7) W2(7x7 row-major, row = hidden-2 neuron) b2(7) W3(7) b3(1)",
    }
    write_sealed(path, meta, {name: getattr(network, name) for name in _ARRAYS})


def _check_layers(meta: dict[str, Any]) -> str | None:
    if meta.get("layers") != list(LAYERS):
        return f"layers {meta.get('layers')!r}, expected {list(LAYERS)}"
    return None


def load_network(path: str | Path) -> NetworkGains:
    """Read and fully validate a gain-network file."""
    path = Path(path)
    meta, arrays = read_sealed(
        path,
        what="gain-network",
        format_name=FORMAT,
        version=VERSION,
        arrays=_ARRAYS,
        error=NetworkError,
        rebuild_hint="refit with `python -m gains fit-nn`",
        check_meta=_check_layers,
    )
    try:
        duration_s = float(meta["duration_s"])
    except (KeyError, TypeError, ValueError) as exc:
        raise NetworkError(f"{path}: incomplete metadata: {exc}") from exc
    try:
        return NetworkGains(
            params=arrays["params"],
            center=arrays["center"],
            scale=arrays["scale"],
            duration_s=duration_s,
            meta=meta,
        )
    except NetworkError as exc:
        raise NetworkError(f"{path}: {exc}") from exc
