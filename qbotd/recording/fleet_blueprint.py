"""The layout a fleet recording opens with: every robot in one xy view, a column of plots each."""

from __future__ import annotations

from collections.abc import Sequence

import rerun.blueprint as rrb

from qbotd.recording.blueprint import whole_run
from qbotd.recording.fleet_columns import FLEET_TIMELINE, ROOT, robot_path

__all__ = ["make_fleet_blueprint"]


def _robot_column(robot_id: str) -> rrb.Vertical:
    base = f"/{robot_path(robot_id)}"
    return rrb.Vertical(
        rrb.TimeSeriesView(origin=f"{base}/error", name=f"{robot_id}: error (m, rad)"),
        rrb.TimeSeriesView(origin=f"{base}/u", name=f"{robot_id}: command (m/s, rad/s)"),
        name=robot_id,
    )


def make_fleet_blueprint(robot_ids: Sequence[str]) -> rrb.Blueprint:
    """The xy view of all robots (paths and references) over the events, then one column
    per robot (in ``robot_ids``' order) of its errors over its commands."""
    left = rrb.Vertical(
        rrb.Spatial2DView(
            origin=f"/{ROOT}", name="xy (world frame, m)", time_ranges=whole_run(FLEET_TIMELINE)
        ),
        rrb.TextLogView(origin=f"/{ROOT}", name="events"),
        row_shares=[3, 1],
    )
    columns = [_robot_column(r) for r in robot_ids]
    return rrb.Blueprint(
        rrb.Horizontal(left, *columns, column_shares=[max(2, len(columns)), *[1] * len(columns)]),
        rrb.TimePanel(timeline=FLEET_TIMELINE),
        collapse_panels=False,
    )
