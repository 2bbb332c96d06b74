"""The simulated base reports when its own process went quiet (a stall of the simulator, not
of the daemon): the gap log's rules, and a real world process stopped with SIGSTOP."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from drivers.kobuki.firmware_gaps import GapLog
from drivers.sim.world import WorldParams, WorldSim


def test_the_gap_log_keeps_the_longest_gap_and_counts_the_long_ones() -> None:
    log = GapLog(period_s=0.02, over_s=0.06)
    for k in range(5):
        log.on_write(1.0 + 0.02 * k, 1.0005 + 0.02 * k)
    log.on_write(1.20, 1.2005)  # the tick began 0.1 s late: no thread could run
    log.on_write(1.22, 1.30)  # began on time, the write came 0.08 s late: stalled inside
    log.on_write(1.32, 1.3205)
    gaps = log.summary()
    assert gaps.over == 2 and gaps.over_s == 0.06
    assert abs(gaps.longest_s - 0.12) < 1e-9 and gaps.at_s == 1.2005
    assert abs(gaps.start_late_s - 0.0995) < 1e-9  # 1.20 - (1.0805 + one period)


def test_a_silence_on_purpose_is_not_a_gap() -> None:
    log = GapLog(period_s=0.02, over_s=0.06)
    log.on_write(1.0, 1.0)
    log.reset()  # a silence or unplug fault: the stream stops on purpose
    log.on_write(2.0, 2.0)
    log.on_write(2.02, 2.02)
    assert log.summary().over == 0 and abs(log.summary().longest_s - 0.02) < 1e-9


def stopped_world(tmp_path: Path, stop_s: float, *args: str, settle_s: float = 0.3) -> str:
    """Run a world simulator, stop its process with SIGSTOP for ``stop_s``, ``settle_s``
    after it said READY (the whole simulator stalls, as a host can make it), then silence
    its base on purpose; its stderr."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "drivers.sim", "--link", str(tmp_path / "k"),
         "--command-port", "0", *args],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert proc.stdout is not None and proc.stdin is not None
        assert proc.stdout.readline().startswith("READY ")
        time.sleep(settle_s)
        proc.send_signal(signal.SIGSTOP)
        time.sleep(stop_s)
        proc.send_signal(signal.SIGCONT)
        time.sleep(0.2)
        proc.stdin.write("kobuki silence 0.8\n")  # on purpose: must not count as a gap
        proc.stdin.flush()
        time.sleep(1.1)
        proc.stdin.write("quit\n")
        proc.stdin.flush()
        return proc.communicate(timeout=30)[1]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)


def test_a_stopped_world_process_says_its_base_went_quiet(tmp_path: Path) -> None:
    err = stopped_world(tmp_path, 0.4, "--standby", "0")  # no pacer to stand in
    match = re.search(r"(\d+) gap\(s\) longer than 60 ms between packets, the longest (\d+) ms", err)
    assert match is not None, err
    assert int(match.group(1)) >= 1
    assert 390 <= int(match.group(2)) < 750, err  # the stop, not the 0.8 s silence
    assert "the simulator's process was stalled" in err


@pytest.mark.timing  # the pacer must get a CPU in time: beside hogs it did not always
@pytest.mark.parametrize("settle_s", [0.3, 0.0], ids=["settled", "right after READY"])
def test_the_standby_pacer_covers_a_stopped_world_process(tmp_path: Path, settle_s: float) -> None:
    """The pacer is a process of its own: a stop of the simulator's process shorter than
    --standby leaves no gap, and the simulator says how many packets the pacer sent. READY
    comes once the pacer serves, so a stop right after it is covered too."""
    err = stopped_world(tmp_path, 0.2, "--standby", "0.3", "-v", settle_s=settle_s)
    assert "gap(s) longer than" not in err, err
    match = re.search(r"its standby pacer sent (\d+) packet\(s\)", err)
    assert match is not None, err
    # one when none went out for 30 ms, then one about every 40 ms (its watchers' wakes)
    assert int(match.group(1)) >= 3


def test_a_standby_beyond_its_bound_is_refused() -> None:
    proc = subprocess.run([sys.executable, "-m", "drivers.sim", "--link", "k", "--standby", "0.7"],
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert proc.returncode == 2 and "--standby: must be in [0, 0.6] s" in proc.stderr, proc.stderr


@pytest.mark.parametrize(("limit_s", "ready_at_start"), [(5.0, True), (0.0, False)])
def test_start_waits_for_the_pacer_as_long_as_it_is_told(
    tmp_path: Path, limit_s: float, ready_at_start: bool, caplog: pytest.LogCaptureFixture
) -> None:
    """The default waits until the pacer serves; 0 does not wait (the pacer's Python takes
    a tenth of a second or more to start, so it cannot serve yet)."""
    world = WorldSim(WorldParams(link_path=str(tmp_path / "k"), pacer_start_s=limit_s))
    try:
        world.start()
        assert world.firmware.standby.ready is ready_at_start
    finally:
        world.stop()
    assert "did not serve within" not in caplog.text


def test_a_pacer_slower_than_the_limit_is_warned_of_and_ready_comes(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "drivers.sim", "--link", str(tmp_path / "k"), "--command-port",
         "0", "--pacer-start-timeout", "0.001", "-v"],
        input="quit\n", capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 0 and proc.stdout.startswith("READY "), proc.stderr
    assert "its standby pacer did not serve within 0.001 s" in proc.stderr, proc.stderr


def test_a_pacer_wait_beyond_its_bound_is_refused() -> None:
    proc = subprocess.run([sys.executable, "-m", "drivers.sim", "--link", "k",
                           "--pacer-start-timeout", "11"],
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert "--pacer-start-timeout: must be in [0, 10] s" in proc.stderr, proc.stderr
