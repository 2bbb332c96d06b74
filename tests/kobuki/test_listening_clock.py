"""ListeningClock: silence counts only over time the reader provably listened."""

from __future__ import annotations

import pytest

from drivers.kobuki.silence import ListeningClock


def test_a_starved_read_does_not_count_as_silence() -> None:
    clock = ListeningClock(stall_s=1.0)
    clock.on_connect(0.0)
    clock.on_read(0.0, 0.001, got_bytes=True, timeout_s=0.01)
    clock.on_packet(0.001)
    # The next read waited 10 ms in the kernel, then 300 ms for the GIL: it listened
    # 10 ms, not 310.
    clock.on_read(0.001, 0.311, got_bytes=False, timeout_s=0.01)
    assert clock.silence_s(0.312) == pytest.approx(0.01)
    # The read after it finds the packets that waited meanwhile.
    clock.on_read(0.311, 0.312, got_bytes=True, timeout_s=0.01)
    clock.on_packet(0.312)
    assert clock.silence_s(0.313) == 0.0


def test_listened_silence_adds_up_read_by_read() -> None:
    clock = ListeningClock(stall_s=1.0)
    clock.on_connect(0.0)
    t = 0.0
    for _ in range(12):
        clock.on_read(t, t + 0.01, got_bytes=False, timeout_s=0.01)
        t += 0.01
    assert clock.silence_s(t) == pytest.approx(0.12)


def test_a_reader_gone_for_longer_than_the_stall_limit_counts_by_the_wall_clock() -> None:
    clock = ListeningClock(stall_s=1.0)
    clock.on_connect(0.0)
    clock.on_read(0.0, 0.01, got_bytes=False, timeout_s=0.01)
    assert clock.silence_s(0.9) == pytest.approx(0.01)
    assert clock.silence_s(1.2) == pytest.approx(1.2)


def test_a_read_waits_until_the_silence_would_pass_the_next_limit() -> None:
    clock = ListeningClock(stall_s=1.0)
    clock.on_connect(0.0)
    clock.on_read(0.0, 0.005, got_bytes=True, timeout_s=0.2)
    clock.on_packet(0.005)
    wait_s = clock.read_timeout_s(0.006, 0.2, 1.0)
    assert wait_s == pytest.approx(0.2, abs=1e-9)  # ends 1 ms past the limit
    # a base silent all that time: the one read shows the silence past the limit
    clock.on_read(0.006, 0.006 + wait_s, got_bytes=False, timeout_s=wait_s)
    assert clock.silence_s(0.21) > 0.2
    assert clock.silence_s(0.21) == pytest.approx(0.201)
    # then the next limit, in waits of at most half the stall limit
    assert clock.read_timeout_s(0.21, 0.2, 1.0) == pytest.approx(0.5)
    clock.on_read(0.21, 0.71, got_bytes=False, timeout_s=0.5)
    assert clock.read_timeout_s(0.71, 0.2, 1.0) == pytest.approx(1.006 - 0.71)


def test_a_late_reader_waits_at_least_a_millisecond() -> None:
    clock = ListeningClock(stall_s=1.0)
    clock.on_connect(0.0)
    assert clock.read_timeout_s(0.5, 0.2, 1.0) == pytest.approx(0.001)
