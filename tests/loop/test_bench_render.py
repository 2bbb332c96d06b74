"""qbotd.bench.render: the text table shows each thread's wakes and the job's wake floor."""

from __future__ import annotations

from qbotd.bench.report import BEFORE, TARGET, render


def _report() -> dict[str, object]:
    return {
        "job": {
            "job_cores": 0.2,
            "job_wakes_hz": 500.0,
            "wake_floor_cores": 0.075,
            "event_wake_floor_cores": 0.03,
            "cpu": [
                {"process": "daemon", "cores": 0.12, "wakes_hz": 350.0,
                 "threads": {"main": 0.08, "natnet-client": 0.04},
                 "thread_wakes_hz": {"main": 210.0, "natnet-client": 140.0}},
            ],  # fmt: skip
        },
        "host": {"wake_cost_s": 0.00015, "event_wake_cost_s": 0.00006,
                 "idle_thread_cores": 0.015, "woken_thread_cores": 0.006,
                 "work_back_to_back_s": 8e-05, "work_after_sleep_s": 0.0002,
                 "work_after_spin_s": 0.00019},  # fmt: skip
        "before": dict(BEFORE),
        "target": dict(TARGET),
    }


def test_the_table_gives_each_threads_wakes_and_the_floor() -> None:
    text = render(_report())
    natnet = next(line for line in text.splitlines() if "natnet-client" in line)
    assert "0.040" in natnet and "140 wakes/s" in natnet
    floor = next(line for line in text.splitlines() if "wakes alone" in line)
    assert "0.030-0.075" in floor and "500 wakes/s x 60-150 us a wake" in floor
    idle = next(line for line in text.splitlines() if "only wakes at 100 Hz" in line)
    assert "0.015" in idle and "0.006" in idle
    spin = next(line for line in text.splitlines() if "after 10 ms of spinning" in line)
    assert "190" in spin and "80" in spin and "0.95 of the sleep's" in spin


def test_a_report_without_wakes_still_renders() -> None:
    report = _report()
    job = report["job"]
    assert isinstance(job, dict)
    for key in ("job_wakes_hz", "wake_floor_cores", "event_wake_floor_cores"):
        del job[key]
    del job["cpu"][0]["thread_wakes_hz"]
    host = report["host"]
    assert isinstance(host, dict)
    del host["work_after_spin_s"]
    text = render(report)
    assert "n/a wakes/s" in text and "n/a-n/a" in text and "n/a of the sleep's" in text


def test_a_job_that_did_not_finish_shows_its_log() -> None:
    report = _report()
    job = report["job"]
    assert isinstance(job, dict)
    job["summary"] = {"mode": "fault"}
    job["log_tail"] = ["WARNING:drivers.sim.world:simulated base of rigid body 1: 1 gap(s)"]
    text = render(report)
    assert "did not finish" in text and "1 gap(s)" in text.splitlines()[-1]
