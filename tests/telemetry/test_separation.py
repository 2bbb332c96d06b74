"""Separation safety through real zenoh sessions: the daemon hears the other robots' state.

Two real daemons on the in-process plant (tests.telemetry.live), the second connected to
the first's loopback endpoint (peer mode, no scouting), or one daemon and a plain zenoh
session putting another robot's ``qbot/<id>/state`` by hand (:class:`Ghost`). The robot
starts at (0.4, 0) on the thesis circle (r = 0.5 m, counter-clockwise from (0.5, 0)).
"""

from __future__ import annotations

import collections
import dataclasses
import math
import re
import time
from collections.abc import Iterator
from dataclasses import dataclass

import pytest

from qbotd.config import Config
from qbotd.runtime.records import Event, TickRecord
from qbotd.telemetry import RobotKeys, ZenohSettings, make_zenoh_config
from qbotd.telemetry.diagnose import connected, open_session
from qbotd.telemetry.schema import encode_tick
from tests.telemetry.live import LiveDaemon, live_config
from tests.telemetry.ticks import make_tick

LIMIT_M = 0.4  # the default [safety] separation_m
MAX_SPEED_MPS = 0.7  # [run] max_wheel_speed_mps: the most one tick can cover
ON_THE_PATH = (0.5 * math.cos(math.radians(60)), 0.5 * math.sin(math.radians(60)))


class Ghost:
    """Another robot's state, put by hand from a plain zenoh session on the daemon's endpoint.

    ``puts`` keeps (monotonic time, x, y) of every put (the test's thread is the only user)."""

    def __init__(self, endpoint: str, robot_id: str = "ghost") -> None:
        config = make_zenoh_config(ZenohSettings(connect=(endpoint,)), client=True)
        self._session = open_session(config)
        self._key = RobotKeys(robot_id).state
        self.puts: list[tuple[float, float, float]] = []
        deadline = time.monotonic() + 3.0
        while not connected(self._session) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert connected(self._session), f"no zenoh transport to {endpoint}"

    def put(self, x_m: float, y_m: float) -> None:
        tick = dataclasses.replace(make_tick(len(self.puts), mode="idle"), pose=(x_m, y_m, 0.0))
        self._session.put(self._key, encode_tick(tick))
        self.puts.append((time.monotonic(), x_m, y_m))

    def close(self) -> None:
        self._session.close()  # type: ignore[no-untyped-call]


def heard(detail: str) -> tuple[float, tuple[float, float]]:
    """The distance and the neighbour's position a separation event names."""
    found = re.fullmatch(
        r"\S+ at ([0-9.]+) m, closer than .* \(it is at \((\S+), (\S+)\) m\)", detail
    )
    assert found is not None, detail
    return float(found[1]), (float(found[2]), float(found[3]))


class Track:
    """An output of the daemon keeping its last ticks' stamp, measured pose and mode.

    Owner: the loop thread appends; the test reads after the run faulted."""

    def __init__(self) -> None:
        self.ticks: collections.deque[TickRecord] = collections.deque(maxlen=3000)

    def record_tick(self, rec: TickRecord) -> None:
        self.ticks.append(rec)

    def record_event(self, ev: Event) -> None:
        """Events are the tap's."""

    def fault_tick(self) -> tuple[float, tuple[float, float]]:
        """How long the tick that faulted came after the one before (the robot drove that
        long unchecked) and where the plant was at it (the plant stops there at once)."""
        ticks = list(self.ticks)
        i = next(i for i, t in enumerate(ticks) if t.mode == "fault")
        return ticks[i].stamp_s - ticks[i - 1].stamp_s, ticks[i].pose_measured[:2]


def tracked(config: Config) -> tuple[LiveDaemon, Track]:
    """A daemon (not started) with a Track among its outputs."""
    live, track = LiveDaemon(config), Track()
    live.service.extra_outputs.append(track)
    return live, track


def at_rest(live: LiveDaemon) -> TickRecord:
    """The first tick recorded in the fault (the mode changes inside the tick, before its
    record reaches the outputs): the plant stopped at once, so its pose is where it stays."""
    assert live.wait_for(lambda: live.tap.last is not None and live.tap.last.mode == "fault", 1.0)
    last = live.tap.last
    assert last is not None
    return last


def events_of(live: LiveDaemon, kind: str) -> list[Event]:
    return [e for e in list(live.tap.events) if e.kind == kind]


def hold(
    live: LiveDaemon, ghost: Ghost, x_m: float, y_m: float, until: str, limit_s: float
) -> None:
    """Put the ghost at (x, y) every 10 ms until the daemon emitted an event ``until``."""
    deadline = time.monotonic() + limit_s
    while not events_of(live, until) and time.monotonic() < deadline:
        ghost.put(x_m, y_m)
        time.sleep(0.01)
    assert events_of(live, until), f"no {until!r} event within {limit_s} s: {live.tap.kinds()}"


@dataclass
class Solo:
    """One daemon (neighbour_timeout_s 0.3 s) with its Track, and a ghost on its endpoint."""

    live: LiveDaemon
    track: Track
    ghost: Ghost


@pytest.fixture
def rig() -> Iterator[Solo]:
    live, track = tracked(live_config(safety__neighbour_timeout_s=0.3))
    with live:
        ghost = Ghost(live.endpoint)
        try:
            yield Solo(live, track, ghost)
        finally:
            ghost.close()


def test_a_run_stops_short_of_a_parked_robot_and_it_cannot_start_beside_it() -> None:
    """Two daemons: qbot2 parked on qbot1's path; qbot1 runs into it and stops at the limit,
    zero commanded; qbot2 is then refused a start next to qbot1."""
    first, track = tracked(live_config(daemon__robot_id="qbot1"))
    first.start()
    try:
        second = LiveDaemon(live_config(
            daemon__robot_id="qbot2", telemetry__connect=(first.endpoint,),
            plant__start_pose=(*ON_THE_PATH, 0.0),
        )).start()  # fmt: skip
        try:
            assert first.wait_for(lambda: events_of(first, "neighbour_seen"), 3.0)
            assert events_of(first, "neighbour_seen")[0].detail.startswith("qbot2 at (0.250")
            with first.client() as client:
                assert client.command("qbot1", "start").ok
                first.wait_mode("fault", timeout_s=5.0)
                assert first.wait_for(lambda: first.daemon.base.stopped(), 1.0)
                with second.client() as other:
                    refused = other.command("qbot2", "start")
            (sep,) = events_of(first, "separation")
            assert sep.detail.startswith("qbot2 at ") and heard(sep.detail)[0] <= LIMIT_M
            assert first.daemon.reason == f"separation: {sep.detail}"
            assert at_rest(first).u == (0.0, 0.0)
            unchecked_s, where = track.fault_tick()  # one period, or more on a loaded machine
            gap_m = math.dist(where, ON_THE_PATH)
            assert LIMIT_M - MAX_SPEED_MPS * unchecked_s <= gap_m < LIMIT_M, (gap_m, unchecked_s)
            assert refused.error is not None and refused.error.startswith(
                "refused: the robot (0.250, 0.433) m is 0."
            ), refused
            assert "from qbot1" in refused.error and second.mode == "idle"
            assert not events_of(first, "neighbour_lost")  # qbot2 kept talking
        finally:
            second.close()
    finally:
        first.close()


@pytest.mark.timing
def test_a_neighbour_driving_closer_stops_the_run_before_the_limit(rig: Solo) -> None:
    """The ghost drives along the circle toward the running robot at 0.1 m/s: the run
    faults with a separation event before the gap to where the ghost really was fell below
    the limit minus one tick at full speed (the check runs every tick, on the heard pose)."""
    solo, ghost = rig.live, rig.ghost
    hold(solo, ghost, *ON_THE_PATH, until="neighbour_seen", limit_s=3.0)
    with solo.client() as client:
        assert client.command("qbot", "start").ok
    angle, w = math.radians(60), 0.1 / 0.5  # clockwise along the circle, toward the robot
    deadline = time.monotonic() + 5.0
    while solo.mode != "fault" and time.monotonic() < deadline:
        ghost.put(0.5 * math.cos(angle), 0.5 * math.sin(angle))
        angle -= w * 0.01
        time.sleep(0.01)
    assert solo.mode == "fault", solo.tap.kinds()
    (sep,) = events_of(solo, "separation")
    assert sep.detail.startswith("ghost at ") and heard(sep.detail)[0] <= LIMIT_M
    truth = [p for p in ghost.puts if p[0] <= sep.stamp_s][-1]  # where the ghost was then
    assert at_rest(solo).u == (0.0, 0.0)
    unchecked_s, where = rig.track.fault_tick()
    gap_m = math.dist(where, truth[1:])
    behind_m = math.dist(heard(sep.detail)[1], truth[1:])  # how old what it heard was
    assert gap_m >= LIMIT_M - (MAX_SPEED_MPS + 0.1) * unchecked_s, (gap_m, behind_m, unchecked_s)


def test_a_start_beside_a_neighbour_is_refused_until_it_is_forgotten(rig: Solo) -> None:
    solo, ghost = rig.live, rig.ghost
    with solo.client() as client:
        hold(solo, ghost, 0.45, 0.05, until="neighbour_seen", limit_s=3.0)
        ghost.put(0.45, 0.05)  # heard just before the start
        refused = client.command("qbot", "start")
        assert refused.error is not None and refused.error.startswith(
            "refused: the robot (0.400, 0.000) m is 0.071 m from ghost at (0.450, 0.050) m"
        ), refused
        assert refused.error.endswith("closer than [safety] separation_m 0.4 m")
        listed = client.status("qbot")["neighbours"]  # what the daemon hears, in its status
        assert set(listed) == {"ghost"} and listed["ghost"]["fresh"] is True
        assert (listed["ghost"]["x_m"], listed["ghost"]["y_m"]) == (0.45, 0.05)
        assert 0.0 <= listed["ghost"]["age_s"] < 0.3
        assert events_of(solo, "start_refused")[-1].detail == refused.error.removeprefix(
            "refused: "
        )
        silent_s = ghost.puts[-1][0]
        assert solo.wait_for(lambda: events_of(solo, "neighbour_lost"), 2.0)
        (lost,) = events_of(solo, "neighbour_lost")
        assert lost.stamp_s - silent_s >= 0.3  # neighbour_timeout_s
        quiet = re.fullmatch(
            r"ghost: no state for ([0-9.]+) s \(neighbour_timeout_s 0.3 s\); forgotten", lost.detail
        )
        assert quiet is not None and float(quiet[1]) >= 0.3, lost.detail
        assert client.status("qbot")["neighbours"]["ghost"]["fresh"] is False
        assert client.command("qbot", "start").ok  # forgotten: nothing beside it now
        solo.wait_mode("running")
        assert client.command("qbot", "stop").ok
    assert len(events_of(solo, "neighbour_lost")) == 1  # said once
    seen = events_of(solo, "neighbour_seen")
    assert [e.detail.split()[0] for e in seen] == ["ghost"]  # never itself ("qbot")


def test_separation_zero_lets_a_robot_start_and_run_on_top_of_another() -> None:
    config = live_config(safety__separation_m=0.0)
    with LiveDaemon(config) as live:
        ghost = Ghost(live.endpoint)
        try:
            for _ in range(20):
                ghost.put(0.4, 0.0)
                time.sleep(0.01)
            with live.client() as client:
                assert client.command("qbot", "start").ok
                live.wait_mode("running")
                for _ in range(30):  # 0.3 s beside it: any separation would have stopped it
                    ghost.put(0.4, 0.0)
                    time.sleep(0.01)
                assert live.mode == "running"
                assert client.command("qbot", "stop").ok
        finally:
            ghost.close()
    kinds = live.tap.kinds()
    assert not {"neighbour_seen", "separation", "start_refused"} & set(kinds), kinds
