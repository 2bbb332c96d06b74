"""A holder of the standby slot that stopped: the pacer sends past it, and the firmware,
resuming in its hold, drops its packet as older than the pacer's.

The slot's lock is a POSIX record lock, the process's: the pacer's side runs in a process
of its own here (a real ``python -c`` on the inherited slot), as the real pacer does.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest

from drivers.kobuki.firmware_gaps import GapLog
from drivers.kobuki.protocol import FEEDBACK_PERIOD_S
from drivers.kobuki.sensors import SensorState, SensorSynth
from drivers.kobuki.standby import FirmwareStandby
from drivers.kobuki.standby_slot import StandbySlot
from drivers.plant import DiffDrivePlant, PlantParams

pytestmark = pytest.mark.system

# The pacer's side: serve() at each of the given times (monotonic, as the parent's: one
# clock for the machine); prints what each did, the bytes written and the lockless count.
PACER = """
import json, sys
from drivers.kobuki.standby_slot import StandbySlot
slot, out = StandbySlot(int(sys.argv[1])), []
done = [slot.serve(float(t), out.append) for t in sys.argv[2:]]
print(json.dumps({"served": done, "bytes": [len(b) for b in out], "stolen": slot.stolen_bare}))
"""


def pacer_serves(slot: StandbySlot, *times_s: float) -> dict[str, list[bool] | list[int] | int]:
    done = subprocess.run(
        [sys.executable, "-c", PACER, str(slot.fd), *map(str, times_s)],
        pass_fds=(slot.fd,), capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    result: dict[str, list[bool] | list[int] | int] = json.loads(done.stdout)
    return result


def test_a_stopped_holder_is_passed_and_its_packet_dropped() -> None:
    plant = DiffDrivePlant(PlantParams())
    synth = SensorSynth(plant.state(), seed=3, plant_wheel_base_m=0.23)
    payload = synth.payload(plant.state(), SensorState(), 20)
    standby = FirmwareStandby(FEEDBACK_PERIOD_S, 0.3)  # no pty: no pacer of its own
    gaps = GapLog(FEEDBACK_PERIOD_S, over_s=3 * FEEDBACK_PERIOD_S)
    try:
        slot = standby.slot
        with standby.locked():  # the firmware's previous packet, 40 ms ago
            slot.publish(time.monotonic() - 0.04, payload, 500.0, 500.0, 0.0)
        with standby.locked():  # a tick whose thread stops in its hold
            taken_s = time.monotonic()
            standby.before_write(payload, taken_s, gaps, plant.state(), 0.0)
            assert not standby.overtaken()
            # 10 ms into the hold: a live holder, left alone; 50 ms: a stopped one, passed
            seen = pacer_serves(slot, taken_s + 0.01, taken_s + 0.05)
            assert seen["served"] == [False, True] and seen["stolen"] == 1, seen
            assert standby.overtaken() and standby.dropped == 1  # its packet is the older
        assert slot.stolen_bare == 1 and slot.total_sent == 1 and standby.stolen == 1
        with standby.locked():  # the next tick sees the pacer's packet and goes after it
            late = time.monotonic()
            standby.before_write(payload, late, gaps, plant.state(), 0.0)
            assert not standby.overtaken()
            slot.publish(late, payload, 500.0, 500.0, 0.0)  # written, then published
        # a free slot is served under its lock, as before: not counted as stolen
        seen = pacer_serves(slot, late + 0.05)
        assert seen["served"] == [True] and seen["stolen"] == 1, seen
        assert standby.dropped == 1
    finally:
        standby.close()



def test_a_holder_stopped_after_its_write_leaves_the_slot_to_the_pacer() -> None:
    plant = DiffDrivePlant(PlantParams())
    payload = SensorSynth(plant.state(), seed=4, plant_wheel_base_m=0.23).payload(
        plant.state(), SensorState(), 20)  # fmt: skip
    standby = FirmwareStandby(FEEDBACK_PERIOD_S, 0.3)
    gaps = GapLog(FEEDBACK_PERIOD_S, over_s=3 * FEEDBACK_PERIOD_S)
    try:
        slot = standby.slot
        with standby.locked():
            slot.publish(time.monotonic() - 0.04, payload, 500.0, 500.0, 0.0)
        with standby.locked():
            tick_s = time.monotonic()
            standby.before_write(payload, tick_s, gaps, plant.state(), 0.0)
            assert not standby.overtaken()
            gaps.on_write(tick_s, tick_s)  # written; the thread stops before it publishes
            seen = pacer_serves(slot, tick_s + 0.05)
            assert seen["served"] == [True] and seen["stolen"] == 1, seen
            standby.offer(payload, plant.state(), 0.0, gaps, tick_s)
            # not published: the pacer's packet stays the latest, for the next tick to follow
            base_s, taken = slot.taken()
            assert base_s < tick_s and len(taken) == 1 and taken[0] == tick_s + 0.05
        assert gaps.summary().longest_s == pytest.approx(0.05)  # the pacer's, logged
    finally:
        standby.close()
