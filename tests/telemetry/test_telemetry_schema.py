"""msgpack schema of state, event and status messages."""

from __future__ import annotations

import dataclasses
import math

import msgpack
import pytest

from qbotd.runtime.records import Event
from qbotd.telemetry import RobotKeys, Status, TelemetryConfigError, TelemetryError, decode_state
from qbotd.telemetry.schema import decode_map, encode_event, encode_status, encode_tick
from tests.telemetry.ticks import make_tick

STATE_FIELDS = {"seq", "t", "stamp", "pose", "nominal", "error", "u", "mode", "gains",
                "pose_age", "lateness", "compute", "pose_measured"}  # fmt: skip


def test_tick_round_trip() -> None:
    rec = make_tick(150)
    msg = msgpack.unpackb(encode_tick(rec))
    assert set(msg) == STATE_FIELDS
    assert msg["seq"] == 150 and msg["t"] == pytest.approx(1.5)
    assert msg["pose"] == list(rec.pose) and len(msg["gains"]) == 6
    sample = decode_state(encode_tick(rec))
    assert sample.pose == rec.pose and sample.u == rec.u and sample.mode == "running"


def test_missing_pose_age_is_nil() -> None:
    rec = make_tick(1)
    rec = dataclasses.replace(rec, pose_age_s=math.nan)
    assert msgpack.unpackb(encode_tick(rec))["pose_age"] is None


def test_event_and_status() -> None:
    ev = msgpack.unpackb(encode_event(Event(kind="fault", stamp_s=3.0, detail="pose stale")))
    assert ev == {"kind": "fault", "stamp": 3.0, "detail": "pose stale", "t": 0.0}
    status = Status(mode="idle", pose_age_s=math.inf, table="t.npz", loop={"overruns": 0},
                    extra={"mode": "shadowed", "battery_v": 15.1})  # fmt: skip
    msg = msgpack.unpackb(encode_status(status, robot_id="r1", telemetry={"dropped": 0}))
    assert msg["mode"] == "idle" and msg["pose_age"] is None and msg["battery_v"] == 15.1
    assert msg["robot"] == "r1" and msg["telemetry"] == {"dropped": 0} and msg["schema"] == 1


@pytest.mark.parametrize(
    "payload",
    [b"\xc1", msgpack.packb([1, 2]), msgpack.packb({"seq": "x"}), b"\x81\xa1a"],
    ids=["garbage", "list", "bad-seq", "truncated"],
)
def test_decode_rejects(payload: bytes) -> None:
    with pytest.raises(TelemetryError):
        decode_state(payload)


def test_decode_map_size_limit() -> None:
    with pytest.raises(TelemetryError, match="exceeds"):
        decode_map(b"\x80" * 70_000)


@pytest.mark.parametrize("robot_id", ["", "a/b", "*", "@admin", "x" * 65, "a b"])
def test_bad_robot_ids(robot_id: str) -> None:
    with pytest.raises(TelemetryConfigError):
        RobotKeys(robot_id)


def test_keys() -> None:
    keys = RobotKeys("qbot2-lab")
    assert keys.state == "qbot/qbot2-lab/state" and keys.cmd("start") == "qbot/qbot2-lab/cmd/start"
    assert keys.alive == "qbot/qbot2-lab/alive" and keys.cmd_all == "qbot/qbot2-lab/cmd/**"
