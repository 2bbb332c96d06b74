"""A qbotd recording (.rrd) read back as the arrays the calibration fits: per tick its
stamp, the command sent, and the pose measured with its age.

Time: ``trajectory_time`` is the tick's stamp minus the run's start while the run is
running (exactly: the daemon sets ``t_s = now_s - t0_s``); the ticks before it (idle,
starting, all at ``t_s = 0``) are placed by their tick number at the loop's period
measured on the running ticks, and the ticks after its end (``t_s`` held) are dropped.
Pose: ``pose_measured`` (the raw mocap pose, when the recording has it and it holds any)
else the recorded ``pose``; its stamp is the tick's stamp minus ``pose_age_s``.

    CalibrationError (ValueError): the file is missing, cut short, not a qbotd recording,
    or holds too little to calibrate; the message is one line.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["CalibrationError", "RecordedRun", "read_recording"]

_NS = 1e-9
# the ticks before a run's first running tick kept for the latency shift (s)
_LEAD_S = 1.0
# the raw mocap pose, three scalars a row (x_m, y_m, theta_rad), in recordings that have it
_MEASURED = "/pose_measured"


class CalibrationError(ValueError):
    """A recording cannot be calibrated; the message says why, in one line."""


@dataclass(frozen=True)
class RecordedRun:
    """One run's ticks in order. stamp_s: tick time from the run's start (s); u_v_mps,
    u_omega_radps: the command sent at that tick; pose (N, 3): x_m, y_m, theta_rad
    (unwrapped) measured, NaN where the tick had none; pose_age_s: the pose's age at the
    tick; running: the tick is in the running phase; source: which pose series was read."""

    stamp_s: np.ndarray
    u_v_mps: np.ndarray
    u_omega_radps: np.ndarray
    pose: np.ndarray
    pose_age_s: np.ndarray
    running: np.ndarray
    source: str

    @property
    def pose_stamp_s(self) -> np.ndarray:
        """Each pose's own stamp: the tick's minus the pose's age."""
        out: np.ndarray = self.stamp_s - self.pose_age_s
        return out


def _columns(path: Path) -> tuple[dict[str, dict[str, Any]], set[str]]:
    """Per entity with ticks: tick numbers, trajectory times and data columns, in tick
    order; and the names of every entity."""
    import rerun.chunk

    if not path.is_file():
        raise CalibrationError(f"{path}: no such recording")
    parts: dict[str, list[Any]] = {}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "no footer": a cut-short file fails below
            for chunk in rerun.chunk.RrdReader(path).stream():
                if {"tick", "trajectory_time"} <= set(chunk.timeline_names):
                    parts.setdefault(str(chunk.entity_path), []).append(chunk.to_record_batch())
                else:
                    parts.setdefault(str(chunk.entity_path), [])
    except (RuntimeError, OSError, ValueError) as exc:
        why = (str(exc).splitlines() or [type(exc).__name__])[0]
        for noise in (f"Failed to read RRD file at {path}: ", "Failed to decode frame: "):
            why = why.replace(noise, "")
        if "Not an RRD file" in why or "too small" in why:
            raise CalibrationError(f"{path}: not a Rerun recording ({why})") from None
        raise CalibrationError(
            f"{path}: cut short or damaged ({why}); repair it first: "
            f"python -m qbotd.recording repair {path}"
        ) from None
    out: dict[str, dict[str, Any]] = {}
    for entity, batches in parts.items():
        if not batches:  # static only (the reference path, the series' names)
            continue
        ticks = np.concatenate([b.column("tick").to_numpy() for b in batches])
        times = np.concatenate(
            [b.column("trajectory_time").cast("int64").to_numpy() for b in batches]
        )
        data = {n: [b.column(n) for b in batches] for n in batches[0].schema.names
                if ":" in n and n in _DATA}  # fmt: skip
        order = np.argsort(ticks, kind="stable")
        out[entity] = {"tick": ticks[order], "t": times[order] * _NS, "data": data, "order": order}
    return out, set(parts)


_DATA = ("Scalars:scalars", "Points2D:positions", "Arrows2D:vectors")


def _values(col: dict[str, Any], name: str, width: int) -> np.ndarray:
    import pyarrow as pa

    arrays = col["data"].get(name)
    if not arrays:
        raise CalibrationError(f"no {name} column")
    flat = pa.concat_arrays([a.combine_chunks() if hasattr(a, "combine_chunks") else a
                             for a in arrays])  # fmt: skip
    while pa.types.is_list(flat.type) or pa.types.is_fixed_size_list(flat.type):
        flat = flat.flatten()
    values = np.asarray(flat.to_numpy(zero_copy_only=False), dtype=np.float64)
    if len(values) != width * len(col["tick"]):
        raise CalibrationError(f"{name}: {len(values)} values for {len(col['tick'])} ticks")
    rows: np.ndarray = values.reshape(-1, width)[col["order"]]
    return rows


def _series(cols: dict[str, dict[str, Any]], entity: str, ticks: np.ndarray,
            name: str = "Scalars:scalars", width: int = 1) -> np.ndarray:  # fmt: skip
    col = cols[entity]
    index = np.searchsorted(col["tick"], ticks)
    index = np.clip(index, 0, len(col["tick"]) - 1)
    out = np.full((len(ticks), width), np.nan)
    hit = col["tick"][index] == ticks
    out[hit] = _values(col, name, width)[index[hit]]
    return out


def read_recording(path: Path | str) -> RecordedRun:
    """The run a qbotd recording holds (its running phase and up to 1 s before it)."""
    path = Path(path)
    cols, static = _columns(path)
    if "/xy/reference" in static and "/u/v" not in cols:
        raise CalibrationError(f"{path}: the recording holds no ticks (the run ended at once)")
    need = ("/u/v", "/u/omega", "/timing/pose_age_s", "/xy/actual", "/xy/robot")
    missing = [e for e in need if e not in cols]
    if missing:
        raise CalibrationError(f"{path}: not a qbotd recording (no {', '.join(missing)} series)")
    ticks = cols["/u/v"]["tick"]
    t = cols["/u/v"]["t"]
    try:
        u_v = _series(cols, "/u/v", ticks)[:, 0]
        u_w = _series(cols, "/u/omega", ticks)[:, 0]
        age = _series(cols, "/timing/pose_age_s", ticks)[:, 0]
        pose = _series(cols, _MEASURED, ticks, width=3) if _MEASURED in cols else None
        if pose is not None and np.isfinite(pose).all(axis=1).any():
            source = "pose_measured"
        else:  # before issue 11, or a run with no raw pose at all (odometry)
            source = "pose"
            xy = _series(cols, "/xy/actual", ticks, "Points2D:positions", 2)
            heading = _series(cols, "/xy/robot", ticks, "Arrows2D:vectors", 2)
            pose = np.column_stack((xy, np.arctan2(heading[:, 1], heading[:, 0])))
    except CalibrationError as exc:
        raise CalibrationError(f"{path}: not a qbotd recording ({exc})") from None
    return _running(path, ticks, t, u_v=u_v, u_w=u_w, pose=pose, age=age, source=source)


def _running(
    path: Path,
    ticks: np.ndarray,
    t: np.ndarray,
    *,
    u_v: np.ndarray,
    u_w: np.ndarray,
    pose: np.ndarray,
    age: np.ndarray,
    source: str,
) -> RecordedRun:
    """Keep the first run's running ticks and the ticks just before; stamp them all."""
    grows = np.flatnonzero(np.diff(t) > 0.0) + 1
    if len(grows) < 10:
        raise CalibrationError(f"{path}: the recording holds no running phase to calibrate on")
    first = int(grows[0]) - 1  # the run's first tick (t_s = 0, the one before t grows)
    end = first + 1
    while end < len(t) and t[end] > t[end - 1]:
        end += 1
    run = slice(first, end)
    dt = np.diff(t[run]) / np.diff(ticks[run])
    period_s = float(np.median(dt))
    lead = first
    while lead > 0 and ticks[lead] - ticks[lead - 1] == 1 and (first - lead) * period_s < _LEAD_S:
        lead -= 1
    keep = slice(lead, end)
    stamp = t[keep].copy()
    stamp[: first - lead] = (ticks[lead:first] - ticks[first]) * period_s
    running = np.zeros(end - lead, dtype=bool)
    running[first - lead :] = True
    p = pose[keep].copy()
    good = np.isfinite(p).all(axis=1)
    if good.sum() > 1:
        p[good, 2] = np.unwrap(p[good, 2])
    return RecordedRun(stamp, u_v[keep], u_w[keep], p, age[keep], running, source)
