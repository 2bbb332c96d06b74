"""An autostart refused for want of a fresh pose tries again within ``[run]
autostart_retry_s``; any other refusal, or one past the window, ends it (the service's loop
thread drives ``AutostartTries``; its answers are checked here on the loop's own times)."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from qbotd.config import Config, ConfigError
from qbotd.control.start_gate import start_refusal
from qbotd.control.table_source import open_table
from qbotd.runtime.autostart import RETRY_PERIOD_S, AutostartTries
from qbotd.runtime.service import Service

# the start's own refusal with no pose, as the daemon words it (qbotd.runtime.daemon._start)
STALE = "refused: " + str(start_refusal(
    None, open_table("builtin:circle_r0.5_T9"), Config().start_gate,
    untracked="rigid body 1 is not tracked: its pose is stale or implausible (gated)"))


def starts(*answers: str | None) -> tuple[list[int], Callable[[], str | None]]:
    """A start that answers these in turn, and a list that grows by one at each call."""
    calls: list[int] = []
    replies = iter(answers)

    def start() -> str | None:
        calls.append(len(calls))
        return next(replies)

    return calls, start


def pending(tries: AutostartTries) -> bool:
    return tries.pending  # read through a call: the loop changes it between the asserts


def test_a_stale_first_pose_is_tried_again_and_the_run_starts() -> None:
    tries = AutostartTries(2.0)
    calls, start = starts(STALE, STALE, None)
    assert tries.attempt(10.0, start) is None and pending(tries)
    assert tries.attempt(10.0 + 0.5 * RETRY_PERIOD_S, start) is None
    assert len(calls) == 1  # not before the retry period
    assert tries.attempt(10.0 + RETRY_PERIOD_S, start) is None
    assert tries.attempt(10.0 + 2 * RETRY_PERIOD_S, start) is None
    assert not pending(tries) and tries.tries == 3 and len(calls) == 3
    assert tries.attempt(20.0, start) is None and len(calls) == 3


def test_the_window_ends_the_retries_and_other_refusals_end_them_at_once() -> None:
    tries = AutostartTries(0.25)
    _, start = starts(STALE, STALE, STALE, STALE)
    outcomes = [tries.attempt(5.0 + k * RETRY_PERIOD_S, start) for k in range(4)]
    assert outcomes[:3] == [None, None, None] and outcomes[3] == STALE and not tries.pending
    outside = "refused: start pose (2.000, 0.000) m is outside the safe start region"
    tries = AutostartTries(2.0)
    _, start = starts(outside)
    assert tries.attempt(1.0, start) == outside and not tries.pending
    tries = AutostartTries(0.0)  # 0: one try, as before
    _, start = starts(STALE)
    assert tries.attempt(1.0, start) == STALE and tries.tries == 1


def test_the_window_comes_from_the_config_and_is_checked() -> None:
    table = open_table("builtin:circle_r0.5_T9")
    for window_s in (0.0, 3.5):
        config = Config().replace(run__autostart_retry_s=window_s)
        service = Service(config, table, install_signals=False, autostart=True)
        assert service._autostart.window_s == window_s and service._autostart.pending
    assert not Service(Config(), table, install_signals=False)._autostart.pending
    assert Config().run.autostart_retry_s == 2.0
    for bad in (-0.1, 61.0):
        with pytest.raises(ConfigError, match="run.autostart_retry_s"):
            Config().replace(run__autostart_retry_s=bad).check()
