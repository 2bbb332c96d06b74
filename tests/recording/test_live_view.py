"""The live view: a real viewer (the rerun CLI) connects to the daemon's server and receives
the run as it is written, with the file's layout; a viewer that never connects, or goes away,
costs the file nothing; view_buffer_mb bounds what the server keeps for a late viewer."""

from __future__ import annotations

import os
import re
import select
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rerun.chunk

from qbotd.config import load_config
from qbotd.config.errors import ConfigError
from qbotd.config.outputs import RecordingSection
from qbotd.recording import Recorder, RecordingError
from qbotd.recording.live import LiveServer
from qbotd.recording.run import RunRecordings
from tests.recording.support import circle, wait_until
from tests.recording.viewer import Viewer, entities, read_ticks
from tests.telemetry.ticks import make_tick

# as tests/system: a shared two-core machine can starve the simulator for over the default
# 100 ms of base silence, a fault that has nothing to do with the live view
LENIENT = "[safety]\nfeedback_timeout_s = 0.5\n"
URL = re.compile(r"rerun\+http://127\.0\.0\.1:\d+/proxy")


def write_ticks(recorder: Recorder, first: int, count: int, batch: int = 100) -> None:
    for start in range(first, first + count, batch):
        recorder.write([make_tick(seq) for seq in range(start, min(first + count, start + batch))])


def test_the_sim_run_reaches_a_viewer_while_it_runs(tmp_path: Path) -> None:
    config = tmp_path / "view.toml"
    config.write_text(LENIENT + "[recording]\nview_port = 0\n")
    record = tmp_path / "run.rrd"
    sim = subprocess.Popen(
        [sys.executable, "-m", "qbotd", "sim", "--view", "--config", str(config), "--json",
         "--no-telemetry", "--duration", "10", "--record", str(record)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    viewer = None
    try:
        viewer = Viewer(read_url(sim, 60.0), tmp_path / "viewer.rrd")
        # the series arrive while the run goes on: 100 ticks (1 s) of a 10 s run
        assert viewer.wait_for(100, 30.0)
        assert sim.poll() is None, "the run ended before the viewer saw it"
        out, err = sim.communicate(timeout=90.0)
        assert sim.returncode == 0, out + err
        assert viewer.wait_exit() == 0  # the stream ended with the daemon: the file is whole
        assert sorted(set(viewer.ticks())) == sorted(read_ticks(record))
        received = rerun.chunk.RrdReader(viewer.path)
        assert [b.application_id for b in received.blueprints()] == ["qbotd"]  # the layout
        assert [r.application_id for r in received.recordings()] == ["qbotd"]
        assert entities(record) - {"/__properties"} <= entities(viewer.path)
    finally:
        if sim.poll() is None:
            sim.kill()
        sim.communicate(timeout=30.0)
        if viewer is not None:
            viewer.kill()


def read_url(proc: subprocess.Popen[str], timeout_s: float) -> str:
    """The live view's address from the daemon's log on stderr."""
    assert proc.stderr is not None
    deadline, seen = time.monotonic() + timeout_s, []
    while time.monotonic() < deadline and proc.poll() is None:
        if select.select([proc.stderr], [], [], 0.5)[0]:
            line = proc.stderr.readline()
            seen.append(line)
            found = URL.search(line) if "live view" in line else None
            if found:
                return found.group(0)
    raise AssertionError("no live view address logged: " + "".join(seen))


def test_qbotd_run_logs_the_address_and_serves_its_run(tmp_path: Path) -> None:
    config = tmp_path / "robot.toml"
    config.write_text(
        'pose_source = "plant"\ndrive_sink = "plant"\n[run]\nautostart = true\n'
        "[telemetry]\nenabled = false\n"
        f'[recording]\ndirectory = "{tmp_path / "runs"}"\nview = true\nview_port = 0\n'
    )
    daemon = subprocess.Popen(
        [sys.executable, "-m", "qbotd", "run", "--config", str(config)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    viewer = None
    try:
        viewer = Viewer(read_url(daemon, 60.0), tmp_path / "viewer.rrd")
        assert viewer.wait_for(100, 30.0)  # the autostarted run, as it goes
        assert daemon.poll() is None
        daemon.send_signal(signal.SIGTERM)
        assert daemon.wait(timeout=30.0) == 0
        assert viewer.wait_exit() == 0
        (recorded,) = (tmp_path / "runs").glob("*.rrd")
        assert set(read_ticks(recorded)) == set(viewer.ticks())
    finally:
        if daemon.poll() is None:
            daemon.kill()
        daemon.communicate(timeout=30.0)
        if viewer is not None:
            viewer.kill()


def test_a_viewer_that_never_comes_or_goes_away_costs_the_file_nothing(tmp_path: Path) -> None:
    with LiveServer(port=0) as live:
        alone = Recorder(tmp_path / "alone.rrd", live_url=live.url)
        alone.start(circle(), threaded=False)
        write_ticks(alone, 0, 3000)
        alone.close()
        assert alone.failure is None and alone.counters().written_ticks == 3000
        assert sorted(read_ticks(tmp_path / "alone.rrd")) == list(range(3000))

        watched = Recorder(tmp_path / "watched.rrd", live_url=live.url)
        watched.start(circle(), threaded=False)
        viewer = Viewer(live.url, tmp_path / "viewer.rrd")
        try:
            write_ticks(watched, 0, 1000)
            assert viewer.wait_for(1000, 30.0)
            os.kill(viewer.proc.pid, signal.SIGSTOP)  # connected, but reads nothing more
            write_ticks(watched, 1000, 5000)  # about 4 MB it does not take
            os.kill(viewer.proc.pid, signal.SIGKILL)  # gone mid-run, without a goodbye
            viewer.proc.wait(timeout=10.0)
            write_ticks(watched, 6000, 2000)
        finally:
            viewer.kill()
        watched.close()
    assert watched.failure is None and watched.counters().written_ticks == 8000
    assert sorted(read_ticks(tmp_path / "watched.rrd")) == list(range(8000))


@pytest.mark.parametrize("buffer_mb", [1, 64])
def test_view_buffer_mb_bounds_what_a_late_viewer_gets(tmp_path: Path, buffer_mb: int) -> None:
    ticks = 8000  # about 8 MB as the server holds it (about 1 kB a tick)
    with LiveServer(port=0, buffer_mb=buffer_mb) as live:
        recorder = Recorder(tmp_path / "run.rrd", live_url=live.url)
        recorder.start(circle(), threaded=False)
        write_ticks(recorder, 0, ticks)  # nobody watching yet
        viewer = Viewer(live.url, tmp_path / "late.rrd")
        try:
            assert wait_until(lambda: ticks - 1 in viewer.ticks(), 30.0, 0.1)
            got = set(viewer.ticks())
        finally:
            viewer.kill()
        recorder.close()
    assert "/xy/reference" in entities(tmp_path / "late.rrd")  # static: never dropped
    assert sorted(read_ticks(tmp_path / "run.rrd")) == list(range(ticks))  # the file: all
    if buffer_mb == 64:
        assert got == set(range(ticks))
    else:  # the newest MiB or so: the oldest were dropped
        assert ticks - 1 in got and 0 not in got and len(got) < ticks // 2


def test_the_view_keys_take_effect(tmp_path: Path) -> None:
    off = RunRecordings(directory=tmp_path, nominal_path=circle, settings=RecordingSection())
    off.close()
    assert off.live is None
    on = RunRecordings(directory=tmp_path, nominal_path=circle,
                       settings=RecordingSection(view=True, view_port=0))  # fmt: skip
    try:
        assert on.live is not None and URL.fullmatch(on.live.url)
        assert on.live.buffer_mb == 64
        with socket.create_connection(("127.0.0.1", on.live.port), timeout=5.0):
            pass  # listening where the url says
        with pytest.raises(RecordingError, match=r"recording\.view_port: .*in use"):
            RunRecordings(directory=tmp_path, nominal_path=circle,
                          settings=RecordingSection(view=True, view_port=on.live.port))  # fmt: skip
    finally:
        on.close()
    with LiveServer("127.0.0.1", 0, buffer_mb=3) as small:
        assert small.buffer_mb == 3


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ('view_host = "localhost"', "recording.view_host: must be an IP address"),
        ("view_port = 70000", "recording.view_port: must be in [0, 65535]"),
        ("view_buffer_mb = 0", "recording.view_buffer_mb: must be in [1, 4096]"),
    ],
)
def test_bad_view_keys_are_refused(tmp_path: Path, line: str, message: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(f"[recording]\n{line}\n")
    with pytest.raises(ConfigError, match=re.escape(message)):
        load_config(path)


def test_a_taken_view_port_is_one_line_naming_the_key(tmp_path: Path) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        config = tmp_path / "view.toml"
        config.write_text(f"{LENIENT}[recording]\nview_port = {taken.getsockname()[1]}\n")
        done = subprocess.run(
            [sys.executable, "-m", "qbotd", "sim", "--view", "--config", str(config),
             "--no-telemetry", "--duration", "1", "--record", str(tmp_path / "r.rrd")],
            capture_output=True, text=True, timeout=90,
        )  # fmt: skip
    assert done.returncode == 1
    assert "cannot start: recording.view_port: cannot serve the live view" in done.stderr
    assert "Traceback" not in done.stderr


def test_view_without_a_recording_is_refused() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "qbotd", "sim", "--view", "--no-record"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert done.returncode == 2 and "drop --no-record" in done.stderr


def test_the_live_view_benchmark_runs_the_three_ways() -> None:
    from qbotd.recording.livebench import live_view_cost

    result = live_view_cost(300).to_dict()
    assert result["ticks"] == 300
    assert all(v > 0.0 for k, v in result.items() if k != "ticks")
    assert all(v < 5.0 for k, v in result.items() if k.endswith("worst_write_s"))  # sanity
