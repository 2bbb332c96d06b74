"""The status the daemon reports on ``qbot/<id>/status``: mode, loop, drivers, pose, table.

Called from a zenoh thread: it only reads values the loop thread writes atomically.
"""

from __future__ import annotations

import math
import time
from typing import Any

from qbotd.recording.run import RunRecordings
from qbotd.runtime.daemon import Daemon
from qbotd.runtime.driver_factory import Drivers
from qbotd.runtime.loop_stats import LoopStats
from qbotd.telemetry import Status

__all__ = ["StatusBoard"]


class StatusBoard:
    """Builds a Status from the daemon, the loop statistics and the drivers' health."""

    def __init__(
        self, daemon: Daemon, stats: LoopStats, drivers: Drivers, *,
        recordings: RunRecordings | None = None,
    ) -> None:  # fmt: skip
        self._daemon = daemon
        self._stats = stats
        self._drivers = drivers
        self._recordings = recordings

    def status(self) -> Status:
        """A snapshot for one status query."""
        d = self._daemon
        snap = self._stats.snapshot()
        health = d.base.health()
        age = health.last_feedback_age_s
        base = "ok" if health.online else "offline"
        if age is not None:
            base += f", feedback {age * 1000:.0f} ms ago"
        fused = d.last_fused
        pose = "none" if fused.pose is None else f"{fused.source}, age {fused.age_s * 1000:.0f} ms"
        extra: dict[str, Any] = {"reason": d.reason, "runs": d.runs, "t": d.t_s, "seq": d.seq}
        mocap = getattr(self._drivers.pose, "counters", None)
        if callable(mocap):  # NatNet: frames, rigid bodies seen, foreign datagrams dropped
            extra["mocap"] = mocap()
        if d.summary is not None:
            extra["last_run"] = {k: v for k, v in d.summary.to_dict().items() if k != "final_error"}
        if d.timed.info is not None:  # when the latest run began (qbotd.runtime.start_at)
            extra["run_start"] = d.timed.info.to_dict()
        table = d.separation.source.snapshot()  # a mapping zenoh swaps, never edits
        if table:
            now_s, timeout_s = time.monotonic(), d.config.safety.neighbour_timeout_s
            extra["neighbours"] = {
                robot_id: {"x_m": n.x_m, "y_m": n.y_m, "age_s": now_s - n.heard_s,
                           "fresh": now_s - n.heard_s <= timeout_s}
                for robot_id, n in sorted(table.items())
            }  # fmt: skip
        rec = self._recordings
        extra["recording"] = {"state": "off"} if rec is None else rec.state.to_dict()
        return Status(
            mode=d.mode.value,
            pose_age_s=None if not math.isfinite(fused.age_s) else fused.age_s,
            table=d.table_name or None,
            loop={
                "rate_hz": snap.rate_hz_measured,
                "lateness_p50_s": snap.lateness_p50_s,
                "lateness_p99_s": snap.lateness_p99_s,
                "lateness_max_s": snap.lateness_max_s,
                "compute_p99_s": snap.compute_p99_s,
                "overruns": snap.overruns,
                "ticks": snap.ticks,
            },
            drivers={
                # a driver's URL, then its state: "plant: ok", "kobuki:///dev/kobuki: ok"
                "base": f"{self._drivers.names.get('base', '?').rstrip(':')}: {base}",
                "pose": f"{self._drivers.names.get('pose', '?').rstrip(':')}: {pose}",
            },
            extra=extra,
        )
