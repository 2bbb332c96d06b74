"""The standby pacer: while the simulated firmware is stalled, a process of its own carries
its feedback on (bounded in time, never twice, never out of order), never across a silence
or an unplug injected on purpose, and never outliving its firmware."""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from drivers.hal import DriveCommand
from drivers.kobuki.driver import KobukiBase
from drivers.kobuki.feedback import decode_feedback
from drivers.kobuki.firmware import KobukiFirmware
from drivers.kobuki.sensors import SensorState, SensorSynth
from drivers.kobuki.standby_slot import StandbySlot, after_timestamp, carried_on, timestamp_of
from drivers.kobuki.state import KobukiFeedback
from drivers.plant import DiffDrivePlant, PlantParams, PlantState
from tests.kobuki.conftest import wait_for

pytestmark = pytest.mark.system


def test_a_packet_is_carried_on_at_the_wheels_and_the_headings_rates() -> None:
    plant = DiffDrivePlant(PlantParams())
    synth = SensorSynth(plant.state(), seed=3, plant_wheel_base_m=0.23)
    payload = synth.payload(plant.state(), SensorState(bumper=1), 20)
    before = decode_feedback(payload)
    after = decode_feedback(carried_on(payload, 0.06, left_tps=1000.0, right_tps=-500.0,
                                       rate_cdeg_s=-30000.0))  # fmt: skip
    b0, b1 = before.basic, after.basic
    assert b0 is not None and b1 is not None
    assert before.inertial is not None and after.inertial is not None
    assert b1.timestamp_ms == (b0.timestamp_ms + 60) & 0xFFFF
    assert b1.left_encoder == (b0.left_encoder + 60) & 0xFFFF  # 1000 ticks/s for 60 ms
    assert b1.right_encoder == (b0.right_encoder - 30) & 0xFFFF
    expected = (before.inertial.angle_cdeg - 1800 + 18000) % 36000 - 18000
    assert after.inertial.angle_cdeg == expected
    assert b1.bumper == 1 and after.cliff_adc == before.cliff_adc  # the rest as it was


def test_a_timestamp_is_moved_up_only_when_it_is_not_later_mod_2_16() -> None:
    payload = bytes([1, 15]) + (65530).to_bytes(2, "little") + bytes(13)
    assert after_timestamp(payload, 65530) is payload  # at the floor: kept
    assert timestamp_of(after_timestamp(payload, 65531)) == 65531
    assert timestamp_of(after_timestamp(payload, 3)) == 3  # 3 comes after 65530 (wrapped)
    assert after_timestamp(payload, 65000) is payload  # already later


def test_the_pacers_count_read_bare_is_the_locked_one() -> None:
    """The firmware's tick start reads the count without the lock (``sent_bare``) and takes
    it only when the pacer sent: both reads must agree."""
    plant = DiffDrivePlant(PlantParams())
    payload = SensorSynth(plant.state(), seed=3, plant_wheel_base_m=0.23).payload(
        plant.state(), SensorState(), 20
    )
    slot = StandbySlot.create(0.02, 0.3, 0.01)
    try:
        sent: list[bytes] = []
        with slot.locked():
            slot.publish(time.monotonic() - 0.05, payload, 0.0, 0.0, 0.0)
        assert slot.sent_bare == 0
        for expected in (1, 2):
            assert slot.serve(time.monotonic() + 0.03 * expected, sent.append)
            with slot.locked():
                assert slot.sent_bare == len(slot.taken()[1]) == expected
        with slot.locked():
            slot.publish(time.monotonic(), payload, 0.0, 0.0, 0.0)
        assert slot.sent_bare == 0 and len(sent) == 2
    finally:
        slot.close()


class StallingPlant(DiffDrivePlant):
    """A plant whose next step takes ``stall_s``: the firmware stalls inside its tick."""

    stall_s = 0.0

    def step(self, dt_s: float) -> PlantState:
        stall_s, self.stall_s = self.stall_s, 0.0
        time.sleep(stall_s)
        return super().step(dt_s)


@pytest.fixture
def standby_firmware(tmp_path: Path) -> Iterator[KobukiFirmware]:
    fw = KobukiFirmware(StallingPlant(PlantParams()), link_path=tmp_path / "kobuki", seed=5,
                        standby_s=0.3)  # fmt: skip
    fw.start()
    yield fw
    fw.stop()


def stall(firmware: KobukiFirmware, seconds: float, where: str) -> None:
    """Stop the firmware's packets for ``seconds`` (as a stalled process would): before a
    tick (its lock held: no thread of it can begin one), inside one (its plant stalls), or
    in the slot's hold (a ticker thread whose vCPU froze while it held the slot: the slot's
    lock is the process's, so this thread holding it is that thread), or as its write
    returns (a frozen vCPU preempts a thread as its system call returns: the packet went
    out on time, the thread then stopped in its hold)."""
    if where == "before a tick":
        with firmware._lock:
            time.sleep(seconds)
        return
    if where == "in the slot's hold":
        with firmware._lock, firmware.standby.locked():
            time.sleep(seconds)
        return
    if where == "as its write returns":
        link = firmware._link
        write = link.write

        def write_then_stop(data: bytes) -> None:
            write(data)
            vars(link).pop("write")  # once
            time.sleep(seconds)

        vars(link)["write"] = write_then_stop
        time.sleep(seconds + 0.05)
        return
    plant = firmware.plant
    assert isinstance(plant, StallingPlant)
    plant.stall_s = seconds
    time.sleep(seconds + 0.05)


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    status = Path(f"/proc/{pid}/stat")
    return not (status.exists() and status.read_text().split(")")[1].split()[0] == "Z")


# timing: the pacer must get a CPU within tens of ms; beside two hogs and the parallel
# test workers it did not always (a 114 ms gap once), which is load, not the pacer.
@pytest.mark.timing
@pytest.mark.parametrize(
    "where", ["before a tick", "inside a tick", "in the slot's hold", "as its write returns"]
)
def test_a_stalled_firmware_keeps_the_driver_fed_in_order(
    standby_firmware: KobukiFirmware, tmp_path: Path, where: str
) -> None:
    fw = standby_firmware
    seen: list[tuple[float, int, int]] = []
    lock = threading.Lock()

    def on_feedback(fb: KobukiFeedback) -> None:
        with lock:
            seen.append((fb.received_s, fb.basic.timestamp_ms, fb.basic.left_encoder))

    base = KobukiBase.from_url(str(tmp_path / "kobuki"), on_feedback=on_feedback)
    try:
        assert base.wait_online(3.0), base.health()
        assert wait_for(lambda: fw.standby.ready, 3.0)
        driving = threading.Event()

        def drive() -> None:  # as a control loop does: a command every 20 ms (bounded)
            for _ in range(200):
                if driving.wait(0.02):
                    return
                base.command(DriveCommand(0.1, 0.0))  # moving: the encoders carry on too

        driver = threading.Thread(target=drive, daemon=True)
        driver.start()
        time.sleep(0.3)
        with lock:
            start = len(seen)
        unheard_before_s = base.health().unheard_s
        stall(fw, 0.25, where)  # past the driver's 0.2 s limit, inside the pacer's 0.3 s
        time.sleep(0.15)
        health = base.health()
        driving.set()
        driver.join(timeout=2.0)
        with lock:
            end = len(seen)
        paused_s = base.health().unheard_s - unheard_before_s
    finally:
        base.close()
    with lock:
        window = seen[start:end]
    assert fw.standby.sent >= 4, fw.standby.sent  # 0.25 s: one after 30 ms, then every ~40
    if where != "before a tick" and where != "inside a tick":  # past the stopped holder
        assert fw.standby.stolen >= 4, fw.standby.stolen
    assert health.online, health
    gaps = [b[0] - a[0] for a, b in zip(window, window[1:], strict=False)]
    # The daemon's default limit is 0.1 s. A gap the reader was paused for (the packets
    # waited in the pty; health's unheard_s) is not the firmware's: 124 ms once beside two
    # hogs and two test workers, on a 2-core machine.
    assert max(gaps) < 0.1 + paused_s, (max(gaps), paused_s)
    steps = [(b[1] - a[1]) & 0xFFFF for a, b in zip(window, window[1:], strict=False)]
    assert all(0 < s < 1000 for s in steps), [s for s in steps if not 0 < s < 1000]  # none equal
    moved = [(b[2] - a[2]) & 0xFFFF for a, b in zip(window, window[1:], strict=False)]
    # forward at 0.1 m/s (~24 ticks a packet), never back by more than the rounding of a
    # carried-on packet against the plant's own (one tick seen)
    signed = [(m + 0x8000 & 0xFFFF) - 0x8000 for m in moved]
    assert all(-2 <= m < 1000 for m in signed), [m for m in signed if not -2 <= m < 1000]
    # the gap log counts the pacer's packets, and a write as issued (before the fix of the
    # last mode, it timed the write when the thread came back: a 0.25 s gap, "0 ms late")
    assert fw.packet_gaps().longest_s < 0.1, fw.packet_gaps()


@pytest.mark.timing
def test_a_stall_longer_than_the_cover_stays_a_silence(tmp_path: Path) -> None:
    fw = KobukiFirmware(DiffDrivePlant(PlantParams()), link_path=tmp_path / "k", standby_s=0.1)
    with fw:
        assert wait_for(lambda: fw.standby.ready, 3.0)
        time.sleep(0.3)  # let the pacer start and see a packet
        stall(fw, 0.5, "before a tick")
        time.sleep(0.1)
        gaps = fw.packet_gaps()
    assert 1 <= fw.standby.sent <= 5  # 0.1 s of 20 ms periods at most
    assert gaps.over >= 1 and gaps.longest_s > 0.3  # the rest of the stall: a real silence


def test_silences_and_unplugs_on_purpose_are_not_covered(
    standby_firmware: KobukiFirmware,
) -> None:
    fw = standby_firmware
    assert wait_for(lambda: fw.standby.ready, 3.0)
    time.sleep(0.2)
    sent = fw.standby.sent
    fw.silence(0.3)
    time.sleep(0.45)
    assert fw.standby.sent == sent  # a silent base stays silent
    first = fw.standby.pacer_pid
    assert first is not None and pid_alive(first)
    fw.unplug(0.3)
    # the pacer goes before the pty closes: its copy would keep the line up
    assert fw.standby.pacer_pid is None and not pid_alive(first)
    assert wait_for(lambda: fw.standby.pacer_pid not in (None, first), 2.0)
    assert wait_for(lambda: fw.packets_sent > 0 and fw.device_path is not None, 1.0)
    assert fw.standby.sent == sent


def test_the_pacer_goes_with_its_firmware(tmp_path: Path) -> None:
    fw = KobukiFirmware(DiffDrivePlant(PlantParams()), link_path=tmp_path / "k", standby_s=0.2)
    with fw:
        pid = fw.standby.pacer_pid
        assert pid is not None and pid_alive(pid)
    assert not pid_alive(pid)
    with pytest.raises(ValueError, match="standby_s"):
        KobukiFirmware(DiffDrivePlant(PlantParams()), link_path=tmp_path / "x", standby_s=0.7)
