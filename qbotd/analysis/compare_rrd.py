"""A comparison as a Rerun recording: both paths over the reference, their difference over
trajectory time, both tracking errors, the summaries, and the layout they open with.

Entities: ``xy/reference`` (static), ``xy/experiment``, ``xy/simulation`` (points per tick,
and each whole path as a static line), ``difference/{x_m,y_m,theta_rad,distance_m}``
(simulation - experiment), ``error/{experiment,simulation}/{ex,ey,etheta}``, ``summary``
(text).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Final

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from qbotd.analysis.compare import Comparison, Track
from qbotd.recording.blueprint import TIMELINE, whole_run

__all__ = ["make_compare_blueprint", "write_comparison"]

_EXP: Final = (30, 120, 230)
_SIM: Final = (230, 120, 30)


def make_compare_blueprint() -> rrb.Blueprint:
    """The xy view beside the difference and the two errors, the summary below."""
    span = whole_run()
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(origin="/xy", name="experiment (blue) and simulation "
                                  "(orange), m", time_ranges=span),  # fmt: skip
                rrb.TextDocumentView(origin="/summary", name="summaries"),
                row_shares=[3, 1],
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="/difference", name="simulation - experiment (m, rad)"),
                rrb.TimeSeriesView(origin="/error/experiment", name="experiment error (m, rad)"),
                rrb.TimeSeriesView(origin="/error/simulation", name="simulation error (m, rad)"),
            ),
            column_shares=[1, 1],
        ),
        rrb.TimePanel(timeline=TIMELINE),
    )


def write_comparison(cmp: Comparison, out: Path) -> None:
    """Write ``cmp`` to ``out`` (.rrd, overwritten); raises OSError when it cannot."""
    out.parent.mkdir(parents=True, exist_ok=True)
    stream = rr.RecordingStream("qbotd-compare")
    try:
        stream.save(out, default_blueprint=make_compare_blueprint())
    except RuntimeError as exc:
        raise OSError(str(exc)) from None
    profile = cmp.table.reference.profile(np.linspace(0.0, cmp.table.duration, 2000))
    reference = np.stack([profile.x_m, profile.y_m], axis=1)
    stream.log("xy/reference", rr.LineStrips2D([reference], colors=[(120, 120, 120)],
                                               radii=[0.003]), static=True)  # fmt: skip
    _path(stream, "xy/experiment", cmp.experiment, _EXP)
    _path(stream, "xy/simulation", cmp.simulation, _SIM)
    exp_t = cmp.experiment.t_s
    diff = cmp.difference
    distance = np.hypot(diff[:, 0], diff[:, 1])
    for name, values in (("x_m", diff[:, 0]), ("y_m", diff[:, 1]), ("theta_rad", diff[:, 2]),
                         ("distance_m", distance)):  # fmt: skip
        _series(stream, f"difference/{name}", exp_t, values)
    for who, track in (("experiment", cmp.experiment), ("simulation", cmp.simulation)):
        for i, name in enumerate(("ex", "ey", "etheta")):
            _series(stream, f"error/{who}/{name}", track.t_s, track.error[:, i])
    text = (f"table {cmp.table_name}; simulated robot: {cmp.model.robot}\n\n"
            + json.dumps(cmp.summaries(), indent=2))  # fmt: skip
    stream.log("summary", rr.TextDocument(text), static=True)
    stream.flush(timeout_sec=10.0)
    stream.disconnect()


def _path(stream: rr.RecordingStream, entity: str, track: Track,
          color: tuple[int, int, int]) -> None:  # fmt: skip
    xy = track.pose[:, :2]
    stream.log(f"{entity}/line", rr.LineStrips2D([xy], colors=[color], radii=[0.002]),
               static=True)  # fmt: skip
    stream.log(entity, rr.Points2D.from_fields(colors=[color], radii=[0.006]), static=True)
    stream.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=track.t_s)],
                        columns=rr.Points2D.columns(positions=xy))  # fmt: skip


def _series(stream: rr.RecordingStream, entity: str, t_s: np.ndarray, values: np.ndarray) -> None:
    stream.log(entity, rr.SeriesLines(names=[entity.rsplit("/", 1)[-1]]), static=True)
    stream.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=t_s)],
                        columns=rr.Scalars.columns(scalars=values))  # fmt: skip
