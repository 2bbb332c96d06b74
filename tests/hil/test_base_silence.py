"""The one silence limit, [safety] feedback_timeout_s, through the factory, the driver and
the daemon, against the simulated firmware on a real pty."""

from __future__ import annotations

import time
from collections.abc import Callable

import pytest

from drivers.kobuki.driver import KobukiBase
from tests.hil.conftest import Hil

pytestmark = pytest.mark.system


def running(rig: Hil) -> bool:
    return rig.mode() == "running"


def test_a_silence_shorter_than_the_configured_limit_is_ridden_out(
    hil: Callable[..., Hil],
) -> None:
    # The driver used to go offline after a fixed 0.2 s whatever the config said.
    rig = hil(safety__feedback_timeout_s=0.6, run__max_duration_s=2.5)
    assert rig.wait_for(lambda: running(rig), 10.0)
    time.sleep(0.5)
    rig.world.firmware.silence(0.35)
    result = rig.finish()
    assert result.mode == "finished", result.reason
    assert not any(e.kind in ("fault", "base_offline") for e in result.events)


@pytest.mark.timing
@pytest.mark.parametrize("limit_s", [0.15, 0.3])
def test_a_silence_longer_than_the_configured_limit_faults_at_the_limit(
    hil: Callable[..., Hil], limit_s: float
) -> None:
    rig = hil(safety__feedback_timeout_s=limit_s)
    assert rig.wait_for(lambda: running(rig), 10.0)
    time.sleep(0.5)
    assert rig.service.drivers is not None
    base = rig.service.drivers.base  # its health() takes the driver's own lock
    assert isinstance(base, KobukiBase), type(base)
    unheard_before_s = base.health().unheard_s
    silent_s = time.monotonic()
    rig.world.firmware.silence(1.0)
    result = rig.finish()
    paused_s = base.health().unheard_s - unheard_before_s
    assert result.mode == "fault" and "feedback silent" in result.reason, result.reason
    assert f"limit {limit_s * 1000:.0f} ms" in result.reason
    fault = next(e for e in result.events if e.kind == "fault")
    # The last packet came up to one feedback period (20 ms) before silence(); the fault
    # then follows the limit within a read step (10 ms) and a loop period (10 ms).
    # Measured on the shared 2-core machine at load 5 to 7 (16 runs, limits 0.1 to 0.3 s):
    # limit - 4 ms to limit + 21 ms, and twice about +160 ms when the reader itself was
    # starved: a silence is only counted while it listens, so the time it was paused
    # (health's unheard_s) delays the fault by as much and is added to the bound.
    late_s = fault.stamp_s - silent_s
    assert limit_s - 0.025 <= late_s <= limit_s + 0.04 + paused_s, (late_s, paused_s)
