"""The separation check on its own: the loop's guard over the real neighbour table.

The table is qbotd.telemetry.neighbours's, fed through ``put`` with a clock the test sets;
the guard is the one the daemon ticks. Runs through zenoh and two daemons are in
tests/telemetry/test_separation.py.
"""

from __future__ import annotations

import math
import re

import pytest

from drivers.hal import Pose2D
from gains import GainTable
from qbotd.config import Config, ConfigError, SafetySection
from qbotd.control.separation import Neighbour, SeparationGuard
from qbotd.control.table_source import open_table
from qbotd.telemetry.neighbours import NeighbourTable

TABLE = "builtin:circle_r0.5_T9"  # starts at (0.5, 0)


class Clock:
    """The table's clock: the test moves it."""

    def __init__(self) -> None:
        self.now_s = 100.0

    def __call__(self) -> float:
        return self.now_s


class Rig:
    """A guard on a neighbour table, the events it emitted."""

    def __init__(self, **safety: float) -> None:
        self.safety = SafetySection(**safety)  # type: ignore[arg-type]
        self.clock = Clock()
        self.table = NeighbourTable("me", self.safety.neighbour_timeout_s, self.clock)
        self.events: list[tuple[str, str]] = []
        self.guard = SeparationGuard(self.safety, lambda k, d, _s: self.events.append((k, d)))
        self.guard.source = self.table

    def hear(self, robot_id: str, x_m: float, y_m: float) -> None:
        self.table.put(Neighbour(robot_id, x_m, y_m, self.clock.now_s))

    def tick(self, x_m: float, y_m: float, dt_s: float = 0.01) -> str | None:
        self.clock.now_s += dt_s
        self.guard.update((x_m, y_m, 0.0), self.clock.now_s)
        return self.guard.violation(self.clock.now_s)

    def kinds(self) -> list[str]:
        return [k for k, _ in self.events]


@pytest.fixture(scope="module")
def table() -> GainTable:
    return open_table(TABLE)


def test_a_neighbour_inside_the_separation_is_a_fault_naming_it() -> None:
    rig = Rig(separation_m=0.4)
    rig.hear("qbot2", 1.0, 0.0)
    assert rig.tick(0.55, 0.0) is None  # 0.45 m: fine
    rig.hear("qbot2", 0.9, 0.0)
    reason = rig.tick(0.55, 0.0)  # 0.35 m
    assert reason is not None and reason.startswith("separation: qbot2 at 0.350 m"), reason
    assert "separation_m 0.4 m" in reason
    assert rig.kinds() == ["neighbour_seen", "separation"]
    assert rig.events[1][1] == reason.removeprefix("separation: ")


def test_the_nearest_neighbour_is_the_one_named() -> None:
    rig = Rig(separation_m=0.5)
    rig.hear("far", 0.0, 0.45)
    rig.hear("near", 0.3, 0.0)
    reason = rig.tick(0.0, 0.0)
    assert reason is not None and "near at 0.300 m" in reason, reason


def test_separation_zero_disables_the_check_and_the_refusal(table: GainTable) -> None:
    rig = Rig(separation_m=0.0)
    rig.hear("qbot2", 0.5, 0.0)
    assert rig.tick(0.5, 0.0) is None  # on top of it
    assert rig.guard.start_refusal(Pose2D(0.5, 0.0, 0.0), table, rig.clock.now_s) is None
    assert rig.events == []
    on = Rig(separation_m=0.01)  # the same place with any separation at all
    on.hear("qbot2", 0.5, 0.0)
    assert on.tick(0.5, 0.0) is not None


def test_a_stale_neighbour_is_forgotten_once_and_counts_again_when_heard() -> None:
    rig = Rig(separation_m=0.4, neighbour_timeout_s=0.2)
    rig.hear("qbot2", 0.1, 0.0)
    assert rig.tick(0.0, 0.0) is not None
    for _ in range(30):  # 0.3 s of ticks: past the timeout
        rig.tick(0.0, 0.0)
    assert rig.tick(0.0, 0.0) is None
    assert rig.kinds().count("neighbour_lost") == 1, rig.events
    lost = next(d for k, d in rig.events if k == "neighbour_lost")
    assert lost.startswith("qbot2: no state for 0.2") and "neighbour_timeout_s 0.2 s" in lost
    rig.hear("qbot2", 0.1, 0.0)
    assert rig.tick(0.0, 0.0) is not None
    assert rig.kinds().count("neighbour_seen") == 2


@pytest.mark.parametrize(("timeout_s", "counts"), [(0.5, True), (0.1, False)])
def test_neighbour_timeout_decides_how_old_a_position_still_counts(
    timeout_s: float, counts: bool
) -> None:
    rig = Rig(separation_m=0.4, neighbour_timeout_s=timeout_s)
    rig.hear("qbot2", 0.1, 0.0)
    reason = rig.tick(0.0, 0.0, dt_s=0.3)  # heard 0.3 s ago
    assert (reason is not None) is counts


def test_start_refused_at_the_robot_or_at_the_start_pose(table: GainTable) -> None:
    rig = Rig(separation_m=0.4)
    rig.hear("qbot2", -0.5, 0.0)
    now_s = rig.clock.now_s
    near_robot = rig.guard.start_refusal(Pose2D(-0.3, 0.0, 0.0), table, now_s)
    assert near_robot is not None and near_robot.startswith(
        "refused: the robot (-0.300, 0.000) m is 0.200 m from qbot2"
    ), near_robot
    assert "[safety] separation_m 0.4 m" in near_robot
    rig.hear("qbot2", 0.5, 0.2)  # beside the table's start (0.5, 0)
    near_start = rig.guard.start_refusal(Pose2D(-0.5, 0.0, 0.0), table, now_s)
    assert near_start is not None and "the start pose (0.500, 0.000) m is 0.200 m" in near_start
    rig.hear("qbot2", 0.0, 0.45)
    assert rig.guard.start_refusal(Pose2D(0.4, 0.0, 0.0), table, now_s) is None


def test_the_table_never_changes_a_snapshot_and_drops_the_long_silent() -> None:
    rig = Rig()
    rig.hear("qbot2", 1.0, 1.0)
    before = rig.table.snapshot()
    rig.hear("qbot3", 2.0, 2.0)
    assert set(before) == {"qbot2"} and set(rig.table.snapshot()) == {"qbot2", "qbot3"}
    rig.clock.now_s += 5.0  # long past twice the timeout: dropped on the next sample
    rig.hear("qbot3", 2.0, 2.0)
    assert set(rig.table.snapshot()) == {"qbot3"}


@pytest.mark.parametrize(
    ("key", "value", "words"),
    [
        ("separation_m", -0.1, "safety.separation_m: must be in [0, 10] m (0: off)"),
        ("neighbour_timeout_s", 0.0, "safety.neighbour_timeout_s: must be in (0, 10] s"),
    ],
)
def test_bad_separation_keys_are_named(key: str, value: float, words: str) -> None:
    with pytest.raises(ConfigError, match=re.escape(words)):
        Config().replace(**{f"safety__{key}": value})


def test_defaults() -> None:
    safety = Config().safety
    assert safety.separation_m == 0.4 and math.isclose(safety.neighbour_timeout_s, 0.5)


def test_without_a_pose_nothing_is_too_close_but_neighbours_are_still_tracked() -> None:
    rig = Rig(separation_m=0.4)
    rig.hear("qbot2", 0.0, 0.0)
    assert rig.tick(math.nan, math.nan) is None
    assert rig.kinds() == ["neighbour_seen"]
