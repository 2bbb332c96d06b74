"""The layout a recording opens with: the xy view beside tracking errors, inputs, gains, timing."""

from __future__ import annotations

from typing import Final

import rerun.blueprint as rrb

__all__ = ["TIMELINE", "make_blueprint", "whole_run"]

TIMELINE: Final = "trajectory_time"


def whole_run(timeline: str = TIMELINE) -> rrb.VisibleTimeRange:
    """A view's time range on ``timeline``: the run from its start up to the time cursor."""
    return rrb.VisibleTimeRange(
        timeline,
        start=rrb.TimeRangeBoundary.infinite(),
        end=rrb.TimeRangeBoundary.cursor_relative(),
    )


def make_blueprint() -> rrb.Blueprint:
    """Spatial 2D view (reference, actual path, robot) plus four time-series views and the log."""
    span = whole_run()
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(origin="/xy", name="xy (world frame, m)", time_ranges=span),
                rrb.TextLogView(origin="/events", name="events"),
                row_shares=[3, 1],
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="/error", name="tracking error (m, rad)"),
                rrb.TimeSeriesView(origin="/u", name="commanded input (m/s, rad/s)"),
                rrb.TimeSeriesView(origin="/gains", name="LQR gains"),
                rrb.TimeSeriesView(origin="/timing", name="pose age, lateness, compute (s)"),
            ),
            column_shares=[1, 1],
        ),
        rrb.TimePanel(timeline=TIMELINE),
    )
