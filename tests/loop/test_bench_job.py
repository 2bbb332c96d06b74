"""``qbotd bench``'s job: a phase that fails is reported in its own section, so the figures
measured before it (the CPU) are kept; every thread that ran in the window is listed."""

from __future__ import annotations

import pytest

from qbotd.bench.job import LOG_TAIL_LINES, _phase, log_tail


def test_a_phase_that_fails_is_reported_not_raised() -> None:
    assert _phase(lambda: {"p50_s": 0.001}) == {"p50_s": 0.001}

    def no_status() -> dict[str, float]:
        raise TimeoutError("no status from qbot within 5 s")

    assert _phase(no_status) == {"error": "TimeoutError: no status from qbot within 5 s"}


def test_a_bug_in_a_phase_is_not_hidden() -> None:
    def bug() -> dict[str, float]:
        raise KeyError("seq")

    with pytest.raises(KeyError):
        _phase(bug)


def test_a_job_that_did_not_finish_keeps_its_logs_last_lines() -> None:
    stderr = b"".join(f"line {i}\n".encode() for i in range(20))
    stderr += b"WARNING:drivers.sim.world:simulated base of rigid body 1: 1 gap(s) ...\n"
    tail = log_tail(stderr)
    assert len(tail) == LOG_TAIL_LINES and tail[-1].startswith("WARNING:drivers.sim.world")
    assert log_tail(b"\xff\xfe not utf-8\n") == ["\ufffd\ufffd not utf-8"]  # never raises


def test_a_phases_dataclass_comes_back_as_a_plain_dict() -> None:
    from qbotd.bench.host import HostFigures

    figures = HostFigures(1e-5, 5e-5, 0.01, 0.005, 4e-5)
    assert _phase(lambda: figures) == {"work_back_to_back_s": 1e-5, "work_after_sleep_s": 5e-5,
                                       "idle_thread_cores": 0.01, "woken_thread_cores": 0.005,
                                       "work_after_spin_s": 4e-5}


def test_a_thread_that_woke_is_listed_though_its_cpu_read_zero() -> None:
    from qbotd.bench.job import _cpu_dict
    from qbotd.bench.proccpu import ProcessCpu, ThreadCpu

    threads = (
        ThreadCpu("main", 0.07, 1, 210.0),
        ThreadCpu("qbotd-recording", 0.0, 1, 9.5),  # no clock tick in a short window
        ThreadCpu("tokio-rt-worker", 0.0, 2, 0.0),  # never ran: left out
    )
    doc = _cpu_dict(ProcessCpu("daemon", 1, 0.07, threads, 219.5))
    assert doc["threads"] == {"main": 0.07, "qbotd-recording": 0.0}
    assert doc["thread_wakes_hz"] == {"main": 210.0, "qbotd-recording": 9.5}
