"""TickRecord (qbotd/runtime/records.py) against the recording's columns.

``qbotd/recording/columns.py`` lays a tick out in ``ROW_LAYOUT`` (the plotted series) and
sends the mode beside the positions (``runmeta.state_columns``); a field added to
TickRecord and not recorded, nor listed here as left out, fails here, naming it.
"""

from __future__ import annotations

import dataclasses

from qbotd.recording.columns import ROW_LAYOUT, tick_rows
from qbotd.runtime.records import TickRecord

# Fields the recording leaves out on purpose, and why.
NOT_RECORDED = {
    "stamp_s": "the bytes a tick (qbotd.recording.runmeta): the trajectory time is the index",
    "nominal": "the reference path is recorded once, static (xy/reference)",
}
BESIDE_THE_ROWS = {"mode"}  # runmeta.state_columns: the run mode codes


def test_every_tick_field_is_recorded_or_listed() -> None:
    tick = {f.name for f in dataclasses.fields(TickRecord)}
    recorded = {name for name, _ in ROW_LAYOUT} | BESIDE_THE_ROWS
    missing = tick - recorded - set(NOT_RECORDED)
    assert not missing, f"TickRecord fields the recording drops unlisted: {sorted(missing)}"
    assert recorded <= tick, f"not TickRecord fields: {sorted(recorded - tick)}"


def test_tick_rows_hold_the_layout() -> None:
    rec = TickRecord(
        seq=7, t_s=1.5, stamp_s=9.0, pose=(1.0, 2.0, 3.0), nominal=(0.0, 0.0, 0.0),
        error=(4.0, 5.0, 6.0), u=(7.0, 8.0), mode="running",
        gains=(9.0, 10.0, 11.0, 12.0, 13.0, 14.0), pose_age_s=15.0, lateness_s=16.0,
        compute_s=17.0, pose_measured=(18.0, 19.0, 20.0),
    )  # fmt: skip
    expected: list[float] = []
    for name, width in ROW_LAYOUT:
        value = getattr(rec, name)
        values = list(value) if isinstance(value, tuple) else [value]
        assert len(values) == width, name
        expected += values
    assert tick_rows([rec]).tolist() == [expected]
