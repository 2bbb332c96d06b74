"""Fault handling through the simulators: bumper, mocap dropouts, an unplugged base, the gate."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import pytest

from drivers.hal import Pose2D
from drivers.kobuki.commands import BaseControl
from drivers.kobuki.protocol import Bumper
from tests.hil.conftest import Hil

pytestmark = pytest.mark.system


def running(rig: Hil) -> bool:
    return rig.mode() == "running"


@pytest.mark.alone
@pytest.mark.timing
def test_bumper_zero_command_within_40_ms(hil: Callable[..., Hil]) -> None:
    rig = hil()
    assert rig.wait_for(lambda: running(rig), 10.0)
    time.sleep(1.0)
    pressed_s = time.monotonic()
    rig.world.firmware.set_sensors(bumper=int(Bumper.CENTRE))

    def stopped_at() -> float | None:
        for rx in rig.world.firmware.received():
            if rx.stamp_s >= pressed_s and rx.command == BaseControl(0, 0):
                return rx.stamp_s
        return None

    assert rig.wait_for(lambda: stopped_at() is not None, 2.0)
    stopped_s = stopped_at()
    assert stopped_s is not None
    latency_s = stopped_s - pressed_s
    assert latency_s < 0.040, f"zero command {latency_s * 1000:.1f} ms after the bumper"
    result = rig.finish()
    assert result.mode == "fault" and "bumper" in result.reason
    assert any(e.kind == "base_bumper_pressed" for e in result.events)


@pytest.mark.timing
def test_short_mocap_dropout_continues(hil: Callable[..., Hil]) -> None:
    rig = hil(run__max_duration_s=4.0)
    assert rig.wait_for(lambda: running(rig), 10.0)
    time.sleep(1.0)
    rig.world.motive.dropout(0.3)
    time.sleep(0.6)
    assert rig.mode() == "running"
    coasted = [t for t in rig.capture.ticks if t.pose_age_s > 0.1 and t.mode == "running"]
    assert coasted and all(math.isfinite(t.pose[0]) for t in coasted)
    result = rig.finish()
    assert result.mode == "finished", result.reason


@pytest.mark.timing
def test_long_mocap_dropout_stops(hil: Callable[..., Hil]) -> None:
    rig = hil()
    assert rig.wait_for(lambda: running(rig), 10.0)
    time.sleep(0.5)
    lost_s = time.monotonic()
    rig.world.motive.dropout(1.0)
    result = rig.finish()
    assert result.mode == "fault" and "mocap lost" in result.reason
    fault = next(e for e in result.events if e.kind == "fault")
    assert 0.45 <= fault.stamp_s - lost_s <= 0.7  # coasting counts from the last fresh pose
    # The service let go of the base only once its feedback showed it at rest.
    assert rig.world.firmware.active_command() == BaseControl(0, 0)
    state = rig.world.plant.state()
    assert state.left_mps == 0.0 and state.right_mps == 0.0


@pytest.mark.timing
def test_unplugged_base_faults_without_crashing(hil: Callable[..., Hil]) -> None:
    rig = hil()
    assert rig.wait_for(lambda: running(rig), 10.0)
    time.sleep(0.5)
    rig.world.firmware.unplug(3.0)
    result = rig.finish()
    assert result.mode == "fault"
    assert "base" in result.reason and ("offline" in result.reason or "silent" in result.reason)
    assert any(e.kind == "fault" for e in result.events)


@pytest.mark.timing
def test_start_outside_the_gate_is_refused(hil: Callable[..., Hil]) -> None:
    rig = hil(start_pose=Pose2D(1.0, 0.0, math.pi / 2))
    result = rig.finish(20.0)
    assert result.refusal is not None and "outside the safe start region" in result.refusal
    assert result.mode == "idle"
    assert all(rx.command == BaseControl(0, 0) for rx in rig.world.firmware.received() if isinstance(rx.command, BaseControl))


@pytest.mark.alone
@pytest.mark.timing
def test_silent_base_faults_after_100_ms(hil: Callable[..., Hil]) -> None:
    rig = hil(safety__feedback_timeout_s=0.1)
    assert rig.wait_for(lambda: running(rig), 10.0)
    time.sleep(0.5)
    silent_s = time.monotonic()
    rig.world.firmware.silence(1.0)
    result = rig.finish()
    assert result.mode == "fault" and "feedback silent" in result.reason
    fault = next(e for e in result.events if e.kind == "fault")
    # The last packet came up to one feedback period (20 ms) before silence(); the fault
    # follows the 100 ms limit within a read step (10 ms) and a loop period (10 ms).
    # Measured at load 5 to 7 on 2 cores: 97 to 121 ms.
    assert 0.075 <= fault.stamp_s - silent_s <= 0.14
