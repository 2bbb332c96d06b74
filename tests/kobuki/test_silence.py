"""The base's silence is what a listening reader heard, with the one limit the caller sets.

A reader that was starved (the GIL held by another thread, the process descheduled) is
not a silent base; a base that really went quiet goes offline within the limit plus one
feedback period.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from drivers.kobuki.driver import KobukiBase
from drivers.kobuki.events import KobukiEvent
from drivers.kobuki.firmware import KobukiFirmware
from drivers.kobuki.protocol import FEEDBACK_PERIOD_S
from drivers.kobuki.state import KobukiFeedback
from tests.kobuki.conftest import wait_for
from tests.kobuki.test_cli import Mock

pytestmark = pytest.mark.system


def _hold_the_gil(seconds: float) -> float:
    """Run one C-level loop that never releases the GIL for about ``seconds``; returns
    how long it held it (a stand-in for a busy thread or a descheduled process).

    The speed is the fastest of five short samples: one sample taken while the process was
    descheduled (a busy CI machine) overstates the time per item and made the hold short
    (0.21 s for 0.5 s asked, in one CI run with three test workers)."""
    n = 200_000
    samples = []
    for _ in range(5):
        t0 = time.monotonic()
        sum(range(n))
        samples.append((time.monotonic() - t0) / n)
    per_item = min(samples)
    t0 = time.monotonic()
    sum(range(int(seconds / per_item)))
    return time.monotonic() - t0


def test_a_reader_starved_of_the_gil_is_not_a_silent_base(tmp_path: Path) -> None:
    # The firmware runs in its own process, so its packets wait in the pty meanwhile.
    mock = Mock(tmp_path / "kobuki")
    try:
        with KobukiBase.from_url(str(tmp_path / "kobuki"), stream_timeout_s=0.1) as base:
            assert base.wait_online(3.0)
            time.sleep(0.1)
            base.events()
            held_s = _hold_the_gil(0.5)
            health = base.health()  # before the reader has had the GIL back
            assert held_s > 0.25, "the hog did not hold the GIL long enough to test anything"
            assert health.online, health
            assert health.last_feedback_age_s is not None
            assert health.last_feedback_age_s < 0.1, (held_s, health.last_feedback_age_s)
            time.sleep(0.2)
            assert "offline" not in [e.kind for e in base.events()]
            assert base.health().online
    finally:
        mock.stop()


@pytest.mark.timing
@pytest.mark.parametrize("limit_s", [0.1, 0.25])
@pytest.mark.parametrize("fault", ["silence", "unplug"])
def test_a_quiet_base_goes_offline_within_the_limit_plus_one_period(
    firmware: KobukiFirmware, link: str, fault: str, limit_s: float
) -> None:
    received: list[float] = []

    def on_feedback(fb: KobukiFeedback) -> None:
        received.append(fb.received_s)

    with KobukiBase.from_url(link, stream_timeout_s=limit_s, on_feedback=on_feedback) as base:
        assert base.wait_online(3.0)
        time.sleep(0.2)
        base.events()
        unheard_before_s = base.health().unheard_s
        getattr(firmware, fault)(1.0)
        log: list[KobukiEvent] = []

        def offline() -> bool:
            log.extend(base.events())
            return any(e.kind == "offline" for e in log)

        assert wait_for(offline, 1.0)
        event = next(e for e in log if e.kind == "offline")
        paused_s = base.health().unheard_s - unheard_before_s
        last_s = max(s for s in list(received) if s <= event.stamp_s)
        silent_s = event.stamp_s - last_s
        # A listening reader sees the limit pass at once: measured at load 5 (2 cores, 16
        # runs) 2 to 10 ms over it; an unplug is seen at once (the read fails). Time the
        # reader was paused is not silence, and delays the fault by as much (CI, two test
        # workers on two cores: 132 ms for a 100 ms limit), so it is added to the bound.
        assert silent_s <= limit_s + FEEDBACK_PERIOD_S + 0.005 + paused_s, (silent_s, paused_s)
        # However paused, the wall clock's bound holds (the reopen limit, 1 s by default).
        assert silent_s <= 1.0 + FEEDBACK_PERIOD_S + 0.05, silent_s
        if fault == "silence":
            assert silent_s > limit_s
