"""``qbotd sim --robots N``: one world with N robots, a zenoh router, N daemons.

Processes: the router (``qbotd router``, qbotd.sim.fleet_router), the world
(``python -m drivers.sim`` with one ``--robot`` per robot: N firmwares on N ptys, one
Motive stream with N rigid bodies),
and per robot ``qbotd run --config <generated>`` (qbotd.sim.fleet_config), a zenoh client
of the router. This process is a client too: it waits until every daemon is idle with a
pose, sends every ``start`` at once (one thread per robot, released together), collects
the events, waits for every run to end, reads each daemon's status (loop statistics, its
own run summary), stops the daemons and then the world, and judges each run on the
world's truth (qbotd.sim.fleet_summary). Every wait has a deadline.
"""

from __future__ import annotations

import logging
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gains import GainTable
from qbotd.control.modes import Mode
from qbotd.control.table_source import open_table
from qbotd.runtime.driver_factory import StartupError
from qbotd.runtime.records import Event
from qbotd.sim.fleet_config import FleetRunParams, write_robot_config, write_zenoh_client
from qbotd.sim.fleet_formation import Formation, RobotPlan, default_start, plan_fleet
from qbotd.sim.fleet_router import fleet_router, free_endpoint
from qbotd.sim.fleet_summary import fleet_figures, robot_truth
from qbotd.sim.fleet_world import fleet_world, terminate
from qbotd.telemetry.client import QbotClient
from qbotd.telemetry.config import ZenohSettings
from qbotd.telemetry.errors import TelemetryError
from qbotd.telemetry.keys import RobotKeys
from qbotd.telemetry.schema import decode_map

__all__ = ["FleetOptions", "run_fleet"]

logger = logging.getLogger(__name__)

_END_KINDS = (Mode.FINISHED.value, Mode.STOPPED.value, Mode.FAULT.value)
_POLL_S = 0.1
_DAEMON_STOP_S = 8.0  # a daemon's bounded shutdown, then SIGKILL
_END_SLACK_S = 30.0  # past the longest run: start-up, the motion wait, a loaded machine
START_LEAD_S = 1.0  # a timed start's instant this far ahead: every command arrives before it


@dataclass(frozen=True)
class FleetOptions:
    """What ``qbotd sim --robots N`` was asked for.

    ready_timeout_s: how long the daemons may take to come up idle with a pose (N Python
    processes starting on a shared machine). router: the endpoint the fleet's zenoh router
    listens on (None: a free loopback port).
    """

    robots: int
    formation: Formation = "follow"
    table: str = "builtin:circle_r0.5_T9"
    x0: tuple[float, float, float] | None = None
    ids: tuple[str, ...] | None = None
    run: FleetRunParams = FleetRunParams()
    world_args: tuple[str, ...] = ()
    ready_timeout_s: float = 60.0
    base_config: dict[str, Any] | None = None  # a --config file's sections, parsed
    router: str | None = None


@dataclass
class _Events:
    """Events per robot. One writer per robot (its zenoh subscriber thread) appends under
    the lock; the job's thread reads copies under it."""

    lock: threading.Lock = field(default_factory=threading.Lock)
    by_robot: dict[str, list[Event]] = field(default_factory=dict)

    def add(self, robot: str, payload: bytes) -> None:
        try:
            m = decode_map(payload)
            ev = Event(str(m["kind"]), float(m["stamp"]), str(m.get("detail") or ""),
                       float(m.get("t") or 0.0))  # fmt: skip
        except (KeyError, TypeError, ValueError):
            return
        with self.lock:
            self.by_robot.setdefault(robot, []).append(ev)

    def taker(self, robot: str) -> Callable[[bytes], None]:
        """The subscriber callback of ``robot``'s events."""
        return lambda payload: self.add(robot, payload)

    def of(self, robot: str) -> list[Event]:
        with self.lock:
            return list(self.by_robot.get(robot, ()))


def run_fleet(opts: FleetOptions) -> dict[str, Any]:
    """Run the fleet; ``{"robots": [summary, ...], "fleet": {...}}``."""
    first = open_table(opts.table, ".")
    plans = plan_fleet(opts.robots, opts.formation, table=opts.table,
                       start_pose=opts.x0 or default_start(first), ids=opts.ids)  # fmt: skip
    tables = {p.table: open_table(p.table, ".") for p in plans}
    with tempfile.TemporaryDirectory(prefix="qbotd-fleet-") as tmp:
        directory = Path(tmp)
        endpoint = opts.router or free_endpoint()
        with fleet_router(endpoint) as router, fleet_world(
            [p.start_pose for p in plans], directory, opts.world_args
        ) as world:
            # The daemons start while the router still comes up: their client config waits
            # for it (fleet_config.write_zenoh_client), and both start-ups take seconds.
            zconf = write_zenoh_client(directory / "zenoh-client.json5", endpoint)
            daemons: list[subprocess.Popen[str]] = []
            try:
                for k, (plan, urls) in enumerate(zip(plans, world.pairs, strict=True), 1):
                    path = directory / f"robot-{k}.toml"
                    write_robot_config(path, plan, urls, zconf, opts.run, base=opts.base_config)
                    daemons.append(_start_daemon(path, directory / f"robot-{k}.log"))
                router.ready()
                logger.info("fleet: world and router up, %d daemons starting", len(plans))
                events, statuses = _drive(opts, plans, tables, endpoint, daemons)
            except StartupError as exc:
                raise StartupError(f"{exc}{_last_words(directory, len(daemons))}") from None
            finally:
                for proc in daemons:
                    terminate(proc, timeout_s=_DAEMON_STOP_S)
            logger.info("fleet: daemons stopped; stopping the world")
            world.stop()
            tracks = [world.truth_track(k) for k in range(1, len(plans) + 1)]
    robots = [
        _robot_summary(plan, tables[plan.table], events[i], statuses[i], track=tracks[i], opts=opts)
        for i, plan in enumerate(plans)
    ]
    return {"robots": robots, "fleet": fleet_figures(robots, events, tracks).to_dict()}


def _last_words(directory: Path, n: int) -> str:
    """The last stderr line of each daemon that wrote one (why a start-up failed)."""
    words = []
    for k in range(1, n + 1):
        lines = (directory / f"robot-{k}.log").read_text(errors="replace").strip().splitlines()
        if lines:
            words.append(f"robot {k}: {lines[-1][-200:]}")
    return "; " + "; ".join(words) if words else ""


def _start_daemon(config: Path, log: Path) -> subprocess.Popen[str]:
    with open(log, "w") as err:
        return subprocess.Popen(
            [sys.executable, "-m", "qbotd", "run", "--config", str(config)],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err, text=True,
        )  # fmt: skip


def _drive(
    opts: FleetOptions, plans: Sequence[RobotPlan], tables: dict[str, GainTable],
    endpoint: str, daemons: Sequence[subprocess.Popen[str]],
) -> tuple[list[list[Event]], list[dict[str, Any]]]:  # fmt: skip
    """Wait for the daemons, start them together, wait for the runs' ends."""
    events = _Events()
    settings = ZenohSettings(listen=(), connect=(endpoint,))
    with QbotClient(settings=settings, timeout_s=2.0) as client:
        subs = [client.subscribe(RobotKeys(p.robot_id).event, events.taker(p.robot_id))
                for p in plans]  # fmt: skip
        try:
            _await_idle(client, plans, daemons, opts.ready_timeout_s)
            logger.info("fleet: %d daemons idle with a pose; starting them", len(plans))
            how, refused = _start_together(client, plans)
            started = [p for p in plans if p.robot_id not in refused]
            longest_s = max(tables[p.table].duration for p in plans)
            if opts.run.duration_s > 0.0:
                longest_s = min(longest_s, opts.run.duration_s)
            deadline = time.monotonic() + longest_s + _END_SLACK_S
            while time.monotonic() < deadline and not all(
                any(e.kind in _END_KINDS for e in events.of(p.robot_id)) for p in started
            ):
                if any(d.poll() is not None for d in daemons):
                    break
                time.sleep(_POLL_S)
            statuses = [
                {**_status(client, p.robot_id), "started_by": how,
                 "start_refused": refused.get(p.robot_id)}
                for p in plans
            ]  # fmt: skip
            logger.info("fleet: every run ended; stopping the daemons")
        finally:
            for sub in subs:
                sub.undeclare()
    return [events.of(p.robot_id) for p in plans], statuses


def _status(client: QbotClient, robot_id: str) -> dict[str, Any]:
    try:
        return client.status(robot_id)
    except TelemetryError as exc:
        logger.warning("no status from %s: %s", robot_id, exc)
        return {}


def _await_idle(
    client: QbotClient, plans: Sequence[RobotPlan], daemons: Sequence[subprocess.Popen[str]],
    timeout_s: float,
) -> None:  # fmt: skip
    deadline = time.monotonic() + timeout_s
    waiting = [p.robot_id for p in plans]
    while waiting:
        for k, proc in enumerate(daemons, 1):
            if proc.poll() is not None:
                raise StartupError(f"the daemon of robot {k} exited with status {proc.returncode}")
        if time.monotonic() >= deadline:
            raise StartupError(f"daemons not idle with a pose within {timeout_s:g} s: {waiting}")
        up = set(client.alive())  # one look for all: a daemon's token comes with its queryables
        for robot in [r for r in waiting if r in up]:
            try:
                status = client.status(robot)
            except TelemetryError:
                continue
            if status.get("mode") == Mode.IDLE.value and status.get("pose_age") is not None:
                waiting.remove(robot)
        if waiting:
            time.sleep(_POLL_S)


def _start_together(client: QbotClient, plans: Sequence[RobotPlan]) -> tuple[str, dict[str, str]]:
    """Every robot started at one instant: a timed start (the start command's ``at``,
    START_LEAD_S ahead on the wall clock) where the daemons take one, else every ``start``
    sent at once (one thread per robot, released by one barrier). Says which it was, and
    which robots refused."""
    at_wall_s = time.time() + START_LEAD_S
    refused = _send_starts(client, [p.robot_id for p in plans], {"at": at_wall_s})
    untimed = [r for r, why in refused.items() if "unknown field" in why and "'at'" in why]
    if untimed:  # daemons without the timed start
        refused = {r: w for r, w in refused.items() if r not in untimed}
        refused |= _send_starts(client, untimed, None)
    if refused:
        logger.warning("start refused: %s", "; ".join(f"{r}: {w}" for r, w in refused.items()))
    return ("concurrent commands" if untimed else "timed start"), refused


def _send_starts(
    client: QbotClient, robots: Sequence[str], args: dict[str, Any] | None
) -> dict[str, str]:
    """``start`` to every robot at once; the refusals by robot id."""
    barrier = threading.Barrier(len(robots))
    refused: dict[str, str] = {}  # each thread writes its own key only

    def start(robot_id: str) -> None:
        try:
            barrier.wait(timeout=10.0)
            reply = client.command(robot_id, "start", args)
            if not reply.ok:
                refused[robot_id] = str(reply.error)
        except (TelemetryError, threading.BrokenBarrierError) as exc:
            refused[robot_id] = str(exc)

    threads = [threading.Thread(target=start, args=(r,), name=f"fleet-start-{r}") for r in robots]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=15.0)
    return refused


def _robot_summary(
    plan: RobotPlan, table: GainTable, events: list[Event], status: dict[str, Any], *,
    track: np.ndarray, opts: FleetOptions,
) -> dict[str, Any]:  # fmt: skip
    end = next((e for e in reversed(events) if e.kind in _END_KINDS), None)
    running = next((e for e in reversed(events) if e.kind == Mode.RUNNING.value), None)
    loop = status.get("loop") or {}
    own = dict(status.get("last_run") or {})
    own.pop("samples", None)
    return {
        "robot_id": plan.robot_id,
        "rigid_body_id": plan.rigid_body_id,
        "table": plan.table,
        "start_pose": list(plan.start_pose),
        "frame_rotation_rad": plan.frame_rotation_rad,
        **own,
        **robot_truth(plan, table, track, events, opts.run.duration_s),
        "mode": end.kind if end is not None else status.get("mode"),
        "reason": end.detail if end is not None else (
            status.get("start_refused") or status.get("reason")),
        "start_s": running.stamp_s - running.t_s if running is not None else None,
        "started_by": status.get("started_by"),
        "start_refused": status.get("start_refused"),
        "loop_rate_hz": loop.get("rate_hz"),
        "lateness_p99_s": loop.get("lateness_p99_s"),
        "overruns": loop.get("overruns"),
        "faults": [e.detail for e in events if e.kind == Mode.FAULT.value],
    }
