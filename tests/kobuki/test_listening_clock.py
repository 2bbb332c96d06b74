"""ListeningClock: silence counts only over time the reader provably listened."""

from __future__ import annotations

import pytest

from drivers.kobuki.silence import ListeningClock


def test_a_starved_read_does_not_count_as_silence() -> None:
    clock = ListeningClock(stall_s=1.0)
    clock.on_connect(0.0)
    clock.on_read(0.0, 0.001, got_bytes=True, timeout_s=0.01)
    clock.on_packet(0.001)
    # The next read was to wait 10 ms and came back 300 ms late: the pause may have
    # covered the wait, so it is credited with nothing, not 310 ms (nor 10).
    clock.on_read(0.001, 0.311, got_bytes=False, timeout_s=0.01)
    assert clock.silence_s(0.312) == 0.0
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


def test_reads_wait_in_steps_until_the_silence_passes_each_limit() -> None:
    clock = ListeningClock(stall_s=1.0)
    clock.on_connect(0.0)
    clock.on_read(0.0, 0.005, got_bytes=True, timeout_s=0.2)
    clock.on_packet(0.005)
    t = 0.005
    waits: list[float] = []
    while clock.silence_s(t) <= 0.1 and len(waits) < 20:  # a base silent all that time
        wait_s = clock.read_timeout_s(t, 0.1, 1.0)
        waits.append(wait_s)
        clock.on_read(t, t + wait_s, got_bytes=False, timeout_s=wait_s)
        t += wait_s
    # no wait longer than a quarter of the default limit; the last ends 1 ms past it
    assert waits == pytest.approx([0.025, 0.025, 0.025, 0.025, 0.001])
    assert clock.silence_s(t) == pytest.approx(0.101)
    # then toward the next limit, in the same steps
    assert clock.read_timeout_s(t, 0.1, 1.0) == pytest.approx(0.025)


def test_a_late_reader_waits_for_the_listening_it_still_owes() -> None:
    # Back 0.5 s after the link opened with nothing heard or listened: a pause is not
    # silence, so the reader still has the whole limit to listen for, in capped steps.
    clock = ListeningClock(stall_s=1.0)
    clock.on_connect(0.0)
    assert clock.read_timeout_s(0.5, 0.2, 1.0) == pytest.approx(0.025)


def test_a_whole_machine_stall_during_a_wait_is_not_silence() -> None:
    # Seen on a throttled VM: the host froze the machine for 100 to 150 ms, the simulated
    # base with it. A reader credited with a wait the freeze covered showed 101 ms of
    # silence and faulted every run.
    clock = ListeningClock(stall_s=1.0)
    clock.on_connect(0.0)
    clock.on_read(0.0, 0.015, got_bytes=True, timeout_s=0.1)
    clock.on_packet(0.015)
    wait_s = clock.read_timeout_s(0.016, 0.1, 1.0)
    assert wait_s == pytest.approx(0.025)
    clock.on_read(0.016, 0.041, got_bytes=False, timeout_s=wait_s)  # before the freeze
    clock.on_read(0.041, 0.146, got_bytes=False, timeout_s=wait_s)  # 80 ms late
    assert clock.silence_s(0.146) == pytest.approx(0.026)  # the gap and the first wait
    # the base, thawed with the machine, is heard on the next read
    clock.on_read(0.146, 0.160, got_bytes=True, timeout_s=0.05)
    clock.on_packet(0.160)
    assert clock.silence_s(0.161) == 0.0


def test_a_read_woken_within_ordinary_scheduling_latency_is_credited_its_wait() -> None:
    clock = ListeningClock(stall_s=1.0)
    clock.on_connect(0.0)
    clock.on_read(0.0, 0.102, got_bytes=False, timeout_s=0.1)
    assert clock.silence_s(0.102) == pytest.approx(0.1)
    clock.on_read(0.102, 0.2, got_bytes=True, timeout_s=0.1)  # bytes, but no packet
    assert clock.silence_s(0.2) == pytest.approx(0.198)


@pytest.mark.parametrize("lateness_s", [0.02, 0.2])
def test_a_dead_base_behind_late_reads_is_silent_by_the_wall_clock_after_the_stall_limit(
    lateness_s: float,
) -> None:
    clock = ListeningClock(stall_s=1.0)
    clock.on_connect(0.0)
    t = 0.0
    for _ in range(100):  # reads that each come back late by more than their 10 ms wait
        clock.on_read(t, t + 0.01 + lateness_s, got_bytes=False, timeout_s=0.01)
        t += 0.01 + lateness_s
        if t > 1.0:
            break
    assert clock.silence_s(0.99) < 0.1
    assert clock.silence_s(t) == pytest.approx(t)


def test_wall_time_not_credited_as_listening_is_counted_as_unheard() -> None:
    clock = ListeningClock(stall_s=1.0)
    clock.on_connect(0.0)
    clock.on_read(0.0, 0.01, got_bytes=False, timeout_s=0.01)  # listened in full
    assert clock.unheard_s == 0.0
    clock.on_read(0.01, 0.31, got_bytes=False, timeout_s=0.01)  # paused: none of it
    assert clock.unheard_s == pytest.approx(0.3)
    clock.on_read(0.33, 0.34, got_bytes=False, timeout_s=0.01)  # a 20 ms gap, 5 credited
    assert clock.unheard_s == pytest.approx(0.315)
    # Listened and unheard add up to the wall clock since the packet.
    assert clock.silence_s(0.34) + clock.unheard_s == pytest.approx(0.34)
    clock.on_packet(0.34)
    assert clock.silence_s(0.34) == 0.0
    assert clock.unheard_s == pytest.approx(0.315)  # a total, not reset by a packet
