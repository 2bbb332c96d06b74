"""The loop's warm-up (``[daemon] warm_lead_s``): a wake that long before each deadline runs
the tick's own read-only path, so the tick itself runs on warm caches. It must change no
result, run once per tick at the lead, give way to a late wake, and come from the config."""

from __future__ import annotations

import threading
import time

import pytest

from drivers.plant_driver import PlantPoseSource
from qbotd.config import Config, ConfigError
from qbotd.control.table_source import open_table
from qbotd.runtime.daemon import Daemon
from qbotd.runtime.loop import FixedRateLoop, LoopError, TickTiming, VirtualClock
from qbotd.runtime.service import Service
from tests.daemon.conftest import Rig


def _loop_with_warm(lead_s: float, clock: VirtualClock) -> tuple[list[float], list[float]]:
    """(when each warm-up ran, each tick's wake) over 20 ticks; each warm-up is for the
    next tick's deadline."""
    warms: list[float] = []
    dues: list[float] = []
    wakes: list[float] = []

    def warm(due_s: float) -> None:
        warms.append(clock.now())
        dues.append(due_s)

    def tick(timing: TickTiming) -> bool:
        wakes.append(timing.woke_s)
        return timing.seq < 19

    FixedRateLoop(100.0, tick, clock=clock, warm=warm, warm_lead_s=lead_s).run()
    if dues:  # the first tick's deadline is the start itself: no time to warm before it
        assert dues == pytest.approx(wakes[1:], abs=1e-9)
    return warms, wakes


def test_the_warm_up_runs_once_per_tick_at_its_lead() -> None:
    warms, wakes = _loop_with_warm(0.0008, VirtualClock())
    assert len(warms) == 19 and len(wakes) == 20
    assert [w - d for w, d in zip(wakes[1:], warms, strict=True)] == pytest.approx([0.0008] * 19)


def test_no_lead_no_warm_up() -> None:
    warms, wakes = _loop_with_warm(0.0, VirtualClock())
    assert warms == [] and len(wakes) == 20


def test_a_wake_too_late_for_the_warm_up_runs_the_tick_instead() -> None:
    """Woken 0.7 ms late for a 0.8 ms lead: 0.1 ms before the deadline is too little."""
    warms, wakes = _loop_with_warm(0.0008, VirtualClock(oversleep_s=0.0007))
    assert warms == [] and len(wakes) == 20


def test_the_lead_must_fit_in_a_period() -> None:
    with pytest.raises(LoopError, match="warm_lead_s"):
        FixedRateLoop(100.0, lambda _t: False, warm=lambda _d: None, warm_lead_s=0.01)
    with pytest.raises(ConfigError, match="daemon.warm_lead_s"):
        Config().replace(daemon__warm_lead_s=0.006).check()  # over half the 10 ms period
    with pytest.raises(ConfigError, match="daemon.warm_lead_s"):
        Config().replace(daemon__warm_lead_s=-0.001).check()


def test_the_warm_up_changes_no_result() -> None:
    """Two daemons on identical plants with the same seeded mocap noise, one warmed before
    every tick: the same records, bit for bit (the estimate, the law and the reference are
    read, never advanced; a driver read would draw the noise and show)."""
    table = open_table("builtin:circle_r0.5_T9")
    plain, warmed = Rig(table), Rig(table)
    for rig in (plain, warmed):
        rig.pose = PlantPoseSource(rig.plant, noise_m=0.002, noise_rad=0.004, seed=3,
                                   clock=rig.clock)  # fmt: skip
        rig.daemon = Daemon(Config(), table, rig.base, rig.pose, outputs=[rig.capture])
        assert rig.start(check_gate=False) is None
    for _ in range(400):  # 4 s: starting, running, the filter and the latency model in use
        warmed.daemon.warm(warmed.now_s + 0.0008)
        warmed.daemon.warm(warmed.now_s)
        plain.step()
        warmed.step()
    assert plain.mode().value == warmed.mode().value == "running"
    assert [repr(r) for r in warmed.capture.ticks] == [repr(r) for r in plain.capture.ticks]
    assert len(plain.capture.ticks) == 400


@pytest.mark.parametrize("lead_s", [0.0, 0.002])
def test_the_service_loop_takes_the_lead_from_the_config(lead_s: float) -> None:
    config = Config().replace(daemon__warm_lead_s=lead_s, telemetry__enabled=False,
                              recording__enabled=False, run__max_duration_s=0.2)  # fmt: skip
    service = Service(config, open_table("builtin:circle_r0.5_T9"), install_signals=False)
    thread = threading.Thread(target=service.run, name="test-service", daemon=True)
    thread.start()
    deadline = time.monotonic() + 10.0
    while service.loop is None and time.monotonic() < deadline:
        time.sleep(0.01)
    try:
        assert service.loop is not None
        assert service.loop.warm_lead_s == lead_s
    finally:
        service.request_stop()
        thread.join(timeout=10.0)
    assert not thread.is_alive()
