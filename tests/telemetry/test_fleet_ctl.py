"""qbotctl for many robots: several --connect endpoints, --all forms, the timed start.

Real daemons on the in-process plant (LiveDaemon, each with its own robot id and loopback
endpoint), real zenoh sessions; qbotctl's own ``main`` in this process (its sessions are
real too), and as a subprocess for the timed start and the stop, whose spreads are the subject.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator
from datetime import UTC, datetime
from pathlib import Path

import msgpack
import pytest

from qbotd.cli.qbotctl import main
from qbotd.telemetry import CommandError, StartCommand, parse_command
from qbotd.telemetry.fleet import default_start_at, parse_start_at, start_all, stop_all
from tests.telemetry.live import LiveDaemon, free_port, live_config
from tests.telemetry.test_qbotctl import qbotctl


def ctl(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    """qbotctl's main in this process: (exit status, stdout, stderr)."""
    capsys.readouterr()
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse
        code = int(exc.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err

CLIENT_JSON5 = """{
  mode: "client",
  listen: { endpoints: [] },
  scouting: { multicast: { enabled: false }, gossip: { enabled: false } },
}
"""


@pytest.fixture
def fleet() -> Iterator[list[LiveDaemon]]:
    """Three daemons, robots r1, r2, r3, each listening on its own loopback port."""
    made: list[LiveDaemon] = []
    try:
        for robot in ("r1", "r2", "r3"):
            made.append(LiveDaemon(live_config(daemon__robot_id=robot)).start())
        yield made
    finally:
        for live in made:
            live.close()


def _connect(daemons: list[LiveDaemon]) -> list[str]:
    return [arg for d in daemons for arg in ("--connect", d.endpoint)]


def test_several_client_mode_endpoints_all_count(
    fleet: list[LiveDaemon], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A client-mode session would connect to the first endpoint only (zenoh 1.x).
    config = tmp_path / "client.json5"
    config.write_text(CLIENT_JSON5)
    nobody = f"tcp/127.0.0.1:{free_port()}"
    c = ["--config", str(config), *_connect(fleet), "--connect", nobody, "--json"]
    code, out, err = ctl(capsys, *c, "list")
    assert code == 0 and json.loads(out) == {"robots": ["r1", "r2", "r3"]}, err
    code, out, err = ctl(capsys, *c, "status", "--all")
    rows = [json.loads(line) for line in out.splitlines()]
    assert code == 0 and [r["robot"] for r in rows] == ["r1", "r2", "r3"]
    assert f"nothing answers at {nobody}" in err  # said, and the others used
    code, out, _ = ctl(capsys, *c, "--id", "r3", "status")  # found on its own endpoint
    assert code == 0 and json.loads(out)["robot"] == "r3"
    code, out, _ = ctl(capsys, *_connect(fleet), "--json", "watch", "--all", "--count", "2",
                       "--interval-ms", "100")  # fmt: skip
    assert code == 0 and {json.loads(line)["robot"] for line in out.splitlines()} == {
        "r1", "r2", "r3"}  # fmt: skip
    every = tmp_path / "fleet.rrd"  # record: one client session per endpoint as well
    code, out, err = ctl(capsys, *c, "record", "--out", str(every), "--duration", "1")
    robots = json.loads(out)["robots"]
    assert code == 0 and sorted(r["robot_id"] for r in robots) == ["r1", "r2", "r3"], err
    assert all(r["states"] >= 10 and r["bad"] == 0 for r in robots), robots
    assert every.stat().st_size > 0


@pytest.mark.alone
@pytest.mark.timing
def test_start_all_at_one_instant_and_stop_all_within_one_period(
    fleet: list[LiveDaemon],
) -> None:
    period_s = 1.0 / fleet[0].config.daemon.rate_hz
    started = qbotctl(*_connect(fleet), "--json", "start", "--all")  # the next whole second
    assert started.returncode == 0, started.stderr
    report = json.loads(started.stdout)
    assert [r["robot"] for r in report["robots"]] == ["r1", "r2", "r3"]
    assert report["at_wall_s"] == int(report["at_wall_s"])
    for live, row in zip(fleet, report["robots"], strict=True):
        assert live.wait_mode("running") == "running"
        assert 0.0 <= row["wall_s"] - report["at_wall_s"] < period_s + 0.005
        assert abs(row["t0_wall_s"] - report["at_wall_s"]) < 1e-3  # t = 0 at the instant
        assert any("timed start at" in e.detail for e in live.tap.events if e.kind == "running")
    assert report["start_spread_s"] < period_s
    time.sleep(0.2)
    stopped = qbotctl(*_connect(fleet), "--json", "stop", "--all")
    body = json.loads(stopped.stdout)
    assert stopped.returncode == 0 and [r["mode"] for r in body["robots"]] == ["stopped"] * 3
    assert all(live.mode == "stopped" for live in fleet)
    assert body["stop_spread_s"] < period_s


def test_timed_start_waits_at_zero_and_a_stop_cancels_it(
    fresh_daemon: Callable[..., LiveDaemon],
) -> None:
    live = fresh_daemon(daemon__robot_id="solo")
    with live.client(timeout_s=1.5) as client:  # the missing robot's wait, below
        past = start_all(client, ["solo"], at_wall_s=time.time() - 1.0)
        assert not past.ok and "in the past" in str(past.robots[0].error)
        pending = client.command("solo", "start", {"at": time.time() + 1.0})
        assert pending.ok and pending.mode == "starting"
        assert live.wait_for(lambda: live.tap.ticks > 0 and live.mode == "starting", 0.3)
        tick = live.tap.last
        assert tick is not None and tick.u == (0.0, 0.0) and tick.t_s == 0.0  # held at zero
        sent_s = time.time()
        outcome = stop_all(client, ["solo", "ghost"])  # a robot that is not there
        solo, ghost = outcome.robots
        assert solo.ok and solo.wall_s is not None and not ghost.ok
        assert "no daemon with robot id 'ghost'" in str(ghost.error)
        assert 0.0 < solo.wall_s - sent_s < 0.5  # not held back for the missing one
        time.sleep(1.1)  # past the instant: the cancelled start never runs
        assert live.mode == "stopped" and "running" not in live.tap.kinds()


@pytest.mark.parametrize(("limit_s", "ok"), [(2.0, False), (60.0, True)])
def test_max_start_delay_limits_how_far_ahead(
    fresh_daemon: Callable[..., LiveDaemon], limit_s: float, ok: bool
) -> None:
    live = fresh_daemon(run__max_start_delay_s=limit_s)
    with live.client() as client:
        reply = client.command("qbot", "start", {"at": time.time() + 3.0})
        assert reply.ok is ok
        if not ok:
            assert reply.error is not None and "run.max_start_delay_s (2 s)" in reply.error
        client.command("qbot", "stop")


def test_start_instant_parsing_and_payload() -> None:
    now = 1_800_000_000.25
    assert parse_start_at("+2.5", now) == now + 2.5
    utc = datetime(2027, 1, 15, 10, 30, tzinfo=UTC).timestamp()
    assert parse_start_at("2027-01-15T10:30:00Z", now) == utc
    assert parse_start_at("2027-01-15T11:30:00+01:00", now) == utc
    local = datetime.fromtimestamp(now).replace(hour=10, minute=30, second=0, microsecond=0)
    assert parse_start_at("10:30:00", now) == local.timestamp()  # today, local time
    assert default_start_at(now) == 1_800_000_001.0 and default_start_at(now + 0.6) == 1.8e9 + 2
    for bad in ("+0", "+x", "soon", "25:00"):
        with pytest.raises(ValueError, match="from now"):
            parse_start_at(bad, now)
    timed, untimed = parse_command("start", msgpack.packb({"at": now})), parse_command("start", b"")
    assert isinstance(timed, StartCommand) and timed.at_wall_s == now
    assert isinstance(untimed, StartCommand) and untimed.at_wall_s is None
    for bad_at in (True, "now", -1.0, float("nan")):
        with pytest.raises(CommandError, match="'at'"):
            parse_command("start", msgpack.packb({"at": bad_at}))


def test_qbotctl_start_at_refused_and_bad_time(
    fresh_daemon: Callable[..., LiveDaemon], capsys: pytest.CaptureFixture[str]
) -> None:
    live = fresh_daemon(run__max_start_delay_s=1.0)
    code, _, err = ctl(capsys, "--connect", live.endpoint, "start", "--at", "+30")
    assert code == 1 and "max_start_delay_s" in err
    code, _, err = ctl(capsys, "start", "--at", "yesterday-ish")
    assert code == 2 and "ISO time" in err
    assert live.mode == "idle"
