"""A recorded run beside its simulation (``qbotd compare``).

The experiment: the recording's ticks of the run (the ones the daemon's summary is built
on: starting and running, and the tick that finished it), summarised as the daemon does
(qbotd.runtime.summary.summarise, the lateness as qbotd.runtime.run_timing), so its figures are the
run's own summary. The simulation:
qbotd.sim.inprocess on the same table, from the pose the run measured at its trajectory time
0, with the run's controller on the robot qbotd.analysis.compare_model picks, at the run's rate,
its pose reaching the controller as late as the run's did (the median pose age of its
running ticks: the motion capture's latency, which the recording measures). A run that
was stopped or faulted is simulated for as long as it lasted.
The difference: the simulated pose at each experiment tick's trajectory time (linear
between the simulation's ticks) minus the measured one.

    ReadError / ConfigError / GainsError: a recording, config or table that cannot be used
    (one line each; the CLI exits 2).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np

from drivers.hal import Pose2D
from gains import GainTable
from qbotd.analysis.compare_model import SimModel, run_config, sim_model
from qbotd.analysis.export import tick_table
from qbotd.config import Config, ConfigError
from qbotd.recording.reader import ReadError, read_tables
from qbotd.runtime.loop_stats import quantile
from qbotd.runtime.records import Event, TickRecord
from qbotd.runtime.summary import RunSummary, summarise
from qbotd.sim.truth import TruthSummary

__all__ = ["Comparison", "Track", "compare_recording"]

logger = logging.getLogger(__name__)

_ACTIVE: Final = ("starting", "running")
_ENDS: Final = ("finished", "stopped", "fault")


@dataclass(frozen=True)
class Track:
    """A run's ticks the summary is built on: trajectory time (N,), pose (N, 3), nominal
    (N, 3) and error (N, 3), world frame, m and rad."""

    t_s: np.ndarray
    pose: np.ndarray
    nominal: np.ndarray
    error: np.ndarray


@dataclass(frozen=True)
class Comparison:
    """Both runs, their summaries, and the difference (simulation - experiment) at the
    experiment's ticks: ``difference`` (N, 3) x_m, y_m, theta_rad."""

    experiment: Track
    simulation: Track
    experiment_summary: RunSummary
    simulation_summary: RunSummary
    simulation_truth: TruthSummary | None
    difference: np.ndarray
    model: SimModel
    pose_latency_s: float
    table: GainTable
    table_name: str
    start: Pose2D

    def summaries(self) -> dict[str, dict[str, Any]]:
        """``{"experiment": summary, "simulation": summary}`` as JSON-ready dicts."""
        out = {}
        for key, summary in (("experiment", self.experiment_summary),
                             ("simulation", self.simulation_summary)):  # fmt: skip
            d = summary.to_dict()
            d.pop("samples", None)
            out[key] = d
        return out


class _Collect:
    """A simulate() output keeping the ticks (the loop is simulate's, on one thread)."""

    def __init__(self) -> None:
        self.ticks: list[TickRecord] = []

    def record_tick(self, rec: TickRecord) -> None:
        self.ticks.append(rec)

    def record_event(self, ev: Event) -> None:
        pass


def experiment_track(table: Any) -> tuple[Track, bool]:
    """The run's summary ticks from an export table, and whether it finished."""
    cols = table.column_names
    t = np.asarray(table.column("t_s").to_numpy(zero_copy_only=False), dtype=np.float64)
    pose = _stack(table, "pose")
    error = _stack(table, "error")
    if "mode" in cols:
        mode = np.asarray(table.column("mode").to_pylist(), dtype=object)
        keep = np.isin(mode, _ACTIVE) & np.isfinite(pose).all(axis=1)
        ends = np.flatnonzero(np.isin(mode, _ENDS))
        last_active = np.flatnonzero(keep)
        finished = False
        if len(last_active) and len(ends):
            after = ends[ends > last_active[-1]]
            if len(after) and mode[after[0]] == "finished":
                keep[after[0]] = True  # the tick that ended the run is in its summary
                finished = True
    else:  # before the recorded modes: the ticks from t_s = 0 while the trajectory time grows
        grows = np.flatnonzero(np.diff(t) > 0.0)
        keep = np.zeros(len(t), dtype=bool)
        if len(grows):
            keep[grows[0] : grows[-1] + 2] = True
        keep &= np.isfinite(pose).all(axis=1)
        finished = False
    if keep.sum() < 2:
        raise ReadError("the recording holds no run (fewer than two ticks with a pose)")
    return Track(t[keep], pose[keep], pose[keep] - error[keep], error[keep]), finished


def _stack(table: Any, prefix: str) -> np.ndarray:
    return np.column_stack([
        np.asarray(table.column(f"{prefix}_{u}").to_numpy(zero_copy_only=False), dtype=np.float64)
        for u in ("x_m", "y_m", "theta_rad")
    ])  # fmt: skip


def _start_pose(track: Track) -> Pose2D:
    """The pose the run measured at trajectory time 0 (its last tick at 0: the one that began
    it), heading wrapped into (-pi, pi]."""
    at_zero = np.flatnonzero(track.t_s <= 0.0)
    x, y, theta = track.pose[at_zero[-1] if len(at_zero) else 0]
    return Pose2D(float(x), float(y), math.atan2(math.sin(theta), math.cos(theta)))


def compare_recording(path: Path | str, *, given: Config | None = None,
                      table_spec: str | None = None) -> Comparison:  # fmt: skip
    """Read the recording at ``path``, re-simulate its run, and compare."""
    from qbotd.control import table_load as tableload
    from qbotd.sim.inprocess import simulate

    rec = read_tables(path)
    ticks = tick_table(rec)
    exp, finished = experiment_track(ticks)
    pose_latency_s = _pose_latency_s(ticks)
    name = table_spec or (rec.meta or {}).get("table") or ""
    if not name:
        raise ConfigError(
            f"{path}: the recording does not name its table (older than run/meta); give --table"
        )
    table = tableload.open_gains(name, run_config(rec.meta), ".")
    model = sim_model(rec.meta, table, name, given)
    floor = model.config.run.path_floor_m
    exp_summary = _with_lateness(
        summarise(exp.t_s, exp.pose[:, :2], exp.error, finished=finished, path_floor_m=floor),
        ticks,
    )
    start = _start_pose(exp)
    config = model.config
    if not finished and exp.t_s[-1] > 0.0:  # stopped or faulted: compare as long a run
        config = config.replace(run__max_duration_s=float(exp.t_s[-1]))
    collect = _Collect()
    result = simulate(table, start, dt_s=1.0 / config.daemon.rate_hz, config=config,
                      check_gate=False, outputs=[collect],
                      pose_latency_s=pose_latency_s)  # fmt: skip
    sim = _sim_track(collect.ticks)
    if result.summary is None or len(sim.t_s) < 2:
        raise ConfigError(f"the simulation did not run: {result.reason}")
    return Comparison(
        experiment=exp, simulation=sim, experiment_summary=exp_summary,
        simulation_summary=result.summary, simulation_truth=result.truth,
        difference=_difference(exp, sim), model=model, pose_latency_s=pose_latency_s,
        table=table, table_name=name,
        start=start,
    )  # fmt: skip


def _with_lateness(summary: RunSummary, table: Any) -> RunSummary:
    """The run's wake-up lateness figures, as qbotd.runtime.run_timing gives them: over the ticks in
    mode starting or running (None in recordings without modes)."""
    if "mode" not in table.column_names:
        return summary
    mode = np.asarray(table.column("mode").to_pylist(), dtype=object)
    late = np.asarray(table.column("lateness_s").to_numpy(zero_copy_only=False), dtype=float)
    late = late[np.isin(mode, _ACTIVE)]
    if not len(late):
        return summary
    return dataclasses.replace(summary, lateness_p50_s=quantile(late, 50.0),
                               lateness_p99_s=quantile(late, 99.0),
                               lateness_max_s=float(late.max()))  # fmt: skip


def _pose_latency_s(table: Any) -> float:
    """The run's median pose age over its running ticks (0 where it has none): what the
    motion capture's latency was, given to the simulated pose."""
    age = np.asarray(table.column("pose_age_s").to_numpy(zero_copy_only=False), dtype=float)
    if "mode" in table.column_names:
        age = age[np.asarray(table.column("mode").to_pylist(), dtype=object) == "running"]
    age = age[np.isfinite(age)]
    return float(np.median(age)) if len(age) else 0.0


def _sim_track(ticks: list[TickRecord]) -> Track:
    """The simulated ticks the daemon's summary holds (gains applied: active, with a pose)."""
    rows = [r for r in ticks if r.mode in _ACTIVE or (r.mode == "finished" and any(r.gains))]
    if not rows:
        return Track(*(np.empty((0, 3)) for _ in range(4)))
    return Track(
        np.array([r.t_s for r in rows]), np.array([r.pose for r in rows]),
        np.array([r.nominal for r in rows]), np.array([r.error for r in rows]),
    )  # fmt: skip


def _difference(exp: Track, sim: Track) -> np.ndarray:
    """Simulation minus experiment at the experiment's trajectory times (the simulation's
    last tick at 0 stands for t = 0; beyond its end, its last pose)."""
    at_zero = np.flatnonzero(sim.t_s <= 0.0)
    first = at_zero[-1] if len(at_zero) else 0
    t, pose = sim.t_s[first:], sim.pose[first:]
    moved = np.concatenate(([True], np.diff(t) > 0.0))
    t, pose = t[moved], pose[moved]
    interp = np.column_stack([np.interp(exp.t_s, t, pose[:, i]) for i in range(3)])
    out: np.ndarray = interp - exp.pose
    return out
