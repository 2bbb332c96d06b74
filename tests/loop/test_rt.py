"""qbotd.runtime.rt in a child process: each step applies or degrades to a warning, never raises.

The steps change the whole process (FIFO priority, locked memory), so they run in a fresh
interpreter, never in the test worker.
"""

from __future__ import annotations

import ctypes
import json
import os
import resource
import subprocess
import sys
import textwrap

import pytest

CHILD = textwrap.dedent(
    """
    import gc, json, logging, os, sys
    logging.basicConfig(level=logging.WARNING)
    from qbotd.runtime import rt
    report = rt.apply_realtime(
        fifo_priority=10, cpus=[0], lock_all_memory=True, timer_slack_ns=1
    )
    policy = os.sched_getscheduler(0)
    gc_report = rt.prepare_gc(disable=True)
    young = rt.collect_young()
    print(json.dumps({
        "fifo_priority": report.fifo_priority,
        "policy_is_fifo": policy == os.SCHED_FIFO,
        "cpus": report.cpus,
        "affinity": sorted(os.sched_getaffinity(0)),
        "memory_locked": report.memory_locked,
        "timer_slack_ns": report.timer_slack_ns,
        "warnings": list(report.warnings),
        "frozen": gc_report.frozen_objects,
        "gc_enabled": gc.isenabled(),
        "young": young,
    }))
    """
)


PR_CAPBSET_DROP = 24
LAST_CAP = 63


def drop_privileges() -> None:
    """In the child before exec: empty the capability bounding set, so even root execs
    with no capabilities, and clamp the real-time and memlock limits."""
    libc = ctypes.CDLL(None, use_errno=True)
    for cap in range(LAST_CAP + 1):
        libc.prctl(PR_CAPBSET_DROP, cap, 0, 0, 0)  # EINVAL past the last cap is fine
    resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
    resource.setrlimit(resource.RLIMIT_MEMLOCK, (65536, 65536))


def run_child(mode: str) -> tuple[dict[str, object], str]:
    proc = subprocess.run(
        [sys.executable, "-c", CHILD, mode],
        preexec_fn=drop_privileges if mode == "unprivileged" else None,
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    return json.loads(proc.stdout), proc.stderr


def check_each_step_applied_or_warned(report: dict[str, object], stderr: str) -> None:
    warnings = report["warnings"]
    assert isinstance(warnings, list)
    if report["fifo_priority"] is None:
        assert any("SCHED_FIFO" in w for w in warnings) and not report["policy_is_fifo"]
        assert "SCHED_FIFO" in stderr  # logged, not only returned
    else:
        assert report["fifo_priority"] == 10 and report["policy_is_fifo"]
    if report["cpus"] is None:
        assert any("affinity" in w for w in warnings)
    else:
        assert report["cpus"] == [0] == report["affinity"]
    if report["memory_locked"] == "":
        assert any("mlockall" in w for w in warnings)
    else:
        assert report["memory_locked"] in ("current", "current+future")
    assert report["timer_slack_ns"] in (1, None)
    assert isinstance(report["frozen"], int) and report["frozen"] > 1000
    assert report["gc_enabled"] is False


def test_as_this_process_is_allowed() -> None:
    report, stderr = run_child("as-is")
    check_each_step_applied_or_warned(report, stderr)


def test_without_privileges_degrades_to_warnings() -> None:
    report, stderr = run_child("unprivileged")
    check_each_step_applied_or_warned(report, stderr)
    # No CAP_SYS_NICE, RLIMIT_RTPRIO 0, no CAP_IPC_LOCK and a 64 KiB memlock limit.
    assert report["fifo_priority"] is None
    assert report["memory_locked"] == ""
    assert report["cpus"] == [0]  # affinity needs no privilege


def test_bad_requests_are_warnings_in_process() -> None:
    from qbotd.runtime import rt

    warnings: list[str] = []
    assert rt.set_fifo_priority(1000, warnings) is None
    assert rt.set_affinity([10_000], warnings) is None
    assert len(warnings) == 2 and "outside" in warnings[0]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="prctl is Linux only")
def test_timer_slack_round_trips_in_a_thread() -> None:
    import threading

    from qbotd.runtime import rt

    seen: list[int | None] = []

    def body() -> None:
        seen.append(rt.set_timer_slack(1000, []))

    t = threading.Thread(target=body)
    t.start()
    t.join(10)
    assert seen == [1000]


GC_CHILD = textwrap.dedent(
    """
    import gc, json
    from qbotd.runtime import rt
    generations = []
    gc.callbacks.append(
        lambda phase, info: generations.append(info["generation"]) if phase == "start" else None
    )
    report = rt.prepare_gc()
    gc.callbacks.clear()
    print(json.dumps({"generations": generations, "frozen": report.frozen_objects,
                      "enabled": gc.isenabled()}))
    gc.unfreeze()
    """
)


def test_prepare_gc_runs_no_full_collection() -> None:
    """A full collection holds the GIL for its whole length (75 to 110 ms of CPU with the
    daemon's modules loaded; 0.3 to 0.8 s wall under load): the drivers' reception threads
    are live when prepare_gc runs, so it must only collect the young generations."""
    proc = subprocess.run(
        [sys.executable, "-c", GC_CHILD],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    report = json.loads(proc.stdout)
    assert report["generations"] and max(report["generations"]) < 2
    assert report["frozen"] > 1000 and report["enabled"] is True
