"""Commands whose caller gave up never run; a stop sticks (a real Daemon on the plant).

The daemon is ticked by a thread here, as the loop would; commands come in through the
same CommandBridge the zenoh queryable uses.
"""

from __future__ import annotations

import math
import random
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field

import pytest

from drivers.hal import Pose2D
from drivers.plant import DiffDrivePlant
from drivers.plant_driver import PlantBase, PlantPoseSource
from gains import GainTable
from qbotd.config import Config
from qbotd.control.modes import Mode
from qbotd.control.table_source import open_table
from qbotd.runtime.command_queue import CANCELLED_BY_STOP, TIMED_OUT, Request
from qbotd.runtime.daemon import Daemon
from qbotd.runtime.records import Event, TickRecord
from qbotd.telemetry import CommandReply, StartCommand, StopCommand
from qbotd.telemetry.glue import CommandBridge

X0 = Pose2D(0.4, 0.0, math.pi / 2)


@dataclass
class Events:
    """An Output keeping the events (the loop thread appends, tests read after joining)."""

    kinds: list[str] = field(default_factory=list)

    def record_tick(self, rec: TickRecord) -> None:
        """Ticks are not kept."""

    def record_event(self, ev: Event) -> None:
        self.kinds.append(ev.kind)


class LoadLog(Daemon):
    """A Daemon that notes every table load it applies (names are unique in the test)."""

    applied: list[str]

    def _load(self, request: Request) -> None:
        self.applied.append(request.table_name or "")
        super()._load(request)


@pytest.fixture(scope="module")
def table() -> GainTable:
    return open_table("builtin:circle_r0.5_T9")


class Ticker:
    """Ticks a daemon on the plant every period_s on a thread (virtual plant time)."""

    def __init__(self, daemon: Daemon, plant: DiffDrivePlant, clock: list[float], period_s: float):
        self.daemon, self.plant, self.clock, self.period_s = daemon, plant, clock, period_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(self.period_s):
            self.daemon.tick(self.clock[0])
            self.plant.step(0.01)
            self.clock[0] += 0.01

    def __enter__(self) -> Ticker:
        self._thread.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self._stop.set()
        self._thread.join(5.0)


def make_daemon(table: GainTable, cls: type[Daemon] = Daemon, /, **config: object) -> tuple[
    Daemon, DiffDrivePlant, list[float], Events
]:  # fmt: skip
    clock = [0.0]
    plant = DiffDrivePlant(pose=X0)
    base = PlantBase(plant, lambda: clock[0])
    pose = PlantPoseSource(plant, clock=lambda: clock[0])
    events = Events()
    cfg = Config().replace(**config) if config else Config()
    daemon = cls(cfg, table, base, pose, table_name="default", outputs=[events])
    return daemon, plant, clock, events


def test_a_request_that_timed_out_is_never_applied(table: GainTable) -> None:
    daemon, plant, clock, events = make_daemon(table)
    assert daemon.submit(Request("start"), timeout_s=0.05) == TIMED_OUT  # nobody ticks
    for _ in range(20):
        daemon.tick(clock[0])
        clock[0] += 0.01
    assert daemon.mode is Mode.IDLE and "starting" not in events.kinds


@pytest.mark.timing
def test_applied_or_cancelled_never_both(table: GainTable) -> None:
    """Many callers with timeouts around one tick: each timed-out load is never applied."""
    daemon, plant, clock, _ = make_daemon(table, LoadLog)
    assert isinstance(daemon, LoadLog)
    daemon.applied = []
    outcomes: dict[str, str | None] = {}
    lock = threading.Lock()
    rng = random.Random(9002)
    timeouts = [rng.uniform(0.0, 0.004) for _ in range(400)]

    def caller(i: int) -> None:
        name = f"t{i}"
        result = daemon.submit(Request("load", table=table, table_name=name), timeout_s=timeouts[i])
        with lock:
            outcomes[name] = result

    with Ticker(daemon, plant, clock, period_s=0.002):
        threads = [threading.Thread(target=caller, args=(i,)) for i in range(len(timeouts))]
        for i, thread in enumerate(threads):
            thread.start()
            if i % 20 == 19:
                time.sleep(0.003)
        for thread in threads:
            thread.join(5.0)
        time.sleep(0.05)  # a few more ticks: a forgotten slot would be applied now
    applied = set(daemon.applied)
    timed_out = {n for n, r in outcomes.items() if r == TIMED_OUT}
    done = {n for n, r in outcomes.items() if r is None}
    assert len(outcomes) == len(timeouts)
    assert not applied & timed_out, sorted(applied & timed_out)[:5]
    assert applied == done
    assert set(outcomes.values()) <= {None, TIMED_OUT}
    assert timed_out and done, (len(timed_out), len(done))  # both sides of the race happened


def mode_of(daemon: Daemon) -> Mode:
    """The daemon's mode now (a call: not narrowed by an earlier check of the attribute)."""
    return daemon.mode


def respond_into(replies: list[CommandReply], lock: threading.Lock) -> object:
    def respond(reply: CommandReply) -> None:
        with lock:
            replies.append(reply)

    return respond


@pytest.mark.timing
def test_a_stop_cancels_every_start_before_it_and_sticks(table: GainTable) -> None:
    daemon, plant, clock, events = make_daemon(table)
    bridge = CommandBridge(daemon, daemon.config)
    starts: list[CommandReply] = []
    stops: list[CommandReply] = []
    lock = threading.Lock()
    try:
        with Ticker(daemon, plant, clock, period_s=0.01):
            first: list[CommandReply] = []
            bridge.accept(StartCommand(), respond_into(first, lock))  # type: ignore[arg-type]
            deadline = time.monotonic() + 10.0
            while daemon.mode is not Mode.RUNNING and time.monotonic() < deadline:
                time.sleep(0.01)
            assert first and first[0].ok and daemon.mode is Mode.RUNNING, (first, daemon.mode)
            for _ in range(200):  # the flood: far more than the queue holds
                bridge.accept(StartCommand(), respond_into(starts, lock))  # type: ignore[arg-type]
            began = time.monotonic()
            bridge.accept(StopCommand(), respond_into(stops, lock))  # type: ignore[arg-type]
            deadline = began + 2.0
            while not stops and time.monotonic() < deadline:
                time.sleep(0.001)
            stop_s = time.monotonic() - began
            time.sleep(1.0)  # 100 ticks after the stop
            kinds = list(events.kinds)
            mode = mode_of(daemon)
    finally:
        bridge.close()
    assert stops and stops[0].ok, stops
    # The stop waits for one tick (10 ms; measured 10 to 40 ms here beside other test runs);
    # 1.5 s is the command timeout plus margin; the old code took 2.6 s and more.
    assert stop_s < 1.5, stop_s
    assert len(starts) == 200, "every start was answered"
    errors = {r.error for r in starts if not r.ok}
    assert errors <= {CANCELLED_BY_STOP, "already starting", "already running"} | {
        e for e in errors if e and e.startswith("busy:")
    }
    assert kinds.count("stopped") == 1, kinds
    assert "starting" not in kinds[kinds.index("stopped") :], kinds
    assert mode is Mode.STOPPED and daemon.runs == 1, (mode, daemon.runs)
    assert not any(r.ok for r in starts)


@pytest.fixture
def bridged(table: GainTable) -> Iterator[tuple[Daemon, CommandBridge]]:
    daemon, *_ = make_daemon(table, telemetry__command_timeout_s=0.05)
    bridge = CommandBridge(daemon, daemon.config)
    try:
        yield daemon, bridge
    finally:
        bridge.close()


@pytest.mark.timing
def test_command_timeout_comes_from_the_config(bridged: tuple[Daemon, CommandBridge]) -> None:
    daemon, bridge = bridged  # nobody ticks: the command can only time out
    replies: list[CommandReply] = []
    began = time.monotonic()
    bridge.accept(StartCommand(), respond_into(replies, threading.Lock()))  # type: ignore[arg-type]
    while not replies and time.monotonic() < began + 2.0:
        time.sleep(0.001)
    assert replies and replies[0].error == TIMED_OUT
    assert time.monotonic() - began < 0.9  # the default 1.0 s would not have answered yet
    assert daemon.mode is Mode.IDLE
