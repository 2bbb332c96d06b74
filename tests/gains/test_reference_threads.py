"""A reference shared by threads: the control loop and the recorder query it at once.

Before issue 9 the heading's branch grid was extended in place (times, then headings, in
two stores), so a second thread could pair new times with old headings and
``np.interp`` raised ``fp and xp are not of the same length``.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from gains import FigureEight, Line, WaypointCurve
from gains.reference import Reference

# Unfixed, the torn grid showed within 2 to 26 ms in 20 of 20 runs (4 threads, loaded 2-core
# machine); half a second per kind is twenty times the slowest of those.
HAMMER_S = 0.5
THREADS = 4


def _kinds() -> list[Reference]:
    t = np.array([0.0, 10.0, 20.0, 30.0, 40.0])
    return [
        FigureEight(0.6, 20.0),
        Line(0.2),
        WaypointCurve(t, np.array([0.0, 1.0, 1.5, 1.0, 0.0]), np.array([0.0, 0.3, 1.0, 1.6, 2.0])),
    ]


@pytest.mark.parametrize("make", range(3), ids=["figure8", "line", "waypoints"])
def test_concurrent_queries_never_see_a_torn_grid(make: int) -> None:
    errors: list[BaseException] = []
    deadline = time.monotonic() + HAMMER_S
    rounds = [0] * THREADS

    def hammer(index: int, ref_box: list[Reference], barrier: threading.Barrier) -> None:
        rng = np.random.default_rng(index)
        for _ in range(100_000):  # bounded in count as well as in time
            try:
                barrier.wait(timeout=5.0)
            except threading.BrokenBarrierError:
                return
            ref = ref_box[0]
            try:
                for t_s in np.sort(rng.uniform(0.0, 40.0, 20)):
                    if index % 2:
                        ref.state_input(float(t_s))  # the loop: one time, growing
                    else:
                        ref.profile(np.linspace(0.0, float(t_s), 50))  # the recorder: a span
            except Exception as exc:  # noqa: BLE001 - any failure is the finding
                errors.append(exc)
                barrier.abort()
                return
            rounds[index] += 1
            if time.monotonic() > deadline:
                barrier.abort()
                return

    box: list[Reference] = [_kinds()[make]]

    def fresh() -> None:  # every round starts from a reference nobody has queried yet
        box[0] = _kinds()[make]

    barrier = threading.Barrier(THREADS, action=fresh)
    threads = [threading.Thread(target=hammer, args=(i, box, barrier)) for i in range(THREADS)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=HAMMER_S + 30.0)
    assert not any(thread.is_alive() for thread in threads)
    assert not errors, f"{len(errors)} failures, first: {errors[0]!r}"
    assert min(rounds) > 0


def test_a_table_covers_its_horizon_so_the_loop_never_grows_the_grid() -> None:
    from gains import build_table

    table = build_table(FigureEight(0.6, 20.0), duration_s=10.0, dt_s=0.05)
    grid = table.reference._grid  # the published grid; private, looked at on purpose
    assert grid.end_s >= table.duration
    for t_s in np.linspace(0.0, table.duration, 201):
        table.nominal_at(float(t_s))
    assert table.reference._grid is grid
    assert not grid.t_s.flags.writeable and not grid.theta_rad.flags.writeable
