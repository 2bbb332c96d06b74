"""``qbotd sim --robots 2`` through the real processes: a router, one world with two
robots (two ptys, one Motive stream with two rigid bodies), two ``qbotd run`` daemons as
zenoh clients of the router, started together and judged on the world's truth."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.system.conftest import endpoint_of, free_port


@pytest.mark.system
def test_two_robots_follow_each_other_on_one_circle(tmp_path: Path) -> None:
    base = tmp_path / "base.toml"
    base.write_text("[safety]\nfeedback_timeout_s = 0.5\n")  # a starved simulator is not the point here
    router = endpoint_of(free_port())
    err_path = tmp_path / "fleet.stderr"
    with open(err_path, "w") as err:
        proc = subprocess.Popen(
            [sys.executable, "-m", "qbotd", "sim", "--robots", "2", "--duration", "2", "--json",
             "--id", "red,blue", "--config", str(base), "--zenoh-listen", router],
            stdout=subprocess.PIPE, stderr=err, text=True, cwd=tmp_path,
        )  # fmt: skip
        try:
            seen = robots_listed_at(router, proc, {"red", "blue"})
            stdout, _ = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=10)
    stderr = err_path.read_text()
    assert proc.returncode == 0, stderr[-3000:]
    # --zenoh-listen is where the fleet's router listens: other tools reach the fleet there
    assert f"the fleet's zenoh router listens on {router}" in stderr
    assert seen == {"red", "blue"}, seen
    out = json.loads(stdout)
    robots, fleet = out["robots"], out["fleet"]
    assert [r["robot_id"] for r in robots] == ["red", "blue"]
    assert [r["rigid_body_id"] for r in robots] == [1, 2]
    for r in robots:
        assert r["mode"] == "finished", r
        assert r["faults"] == [] and r["truth_path_length_m"] > 0.3, r
        # each judged in its own frame: the same small error as one robot alone
        assert r["truth_max_position_error_m"] < 0.15, r
    assert robots[1]["frame_rotation_rad"] == pytest.approx(-math.pi)
    assert robots[1]["start_pose"][:2] == pytest.approx([-0.4, 0.0], abs=1e-9)
    assert fleet["robots"] == fleet["finished"] == 2 and fleet["faults"] == []
    # opposite each other on r = 0.4 .. 0.5: never closer than 0.8 m
    assert 0.75 < fleet["min_separation_m"] <= 1.05, fleet
    assert 0.0 <= fleet["start_spread_s"] < 0.1, fleet


def robots_listed_at(
    endpoint: str, fleet: subprocess.Popen[str], wanted: set[str], timeout_s: float = 60.0
) -> set[str]:
    """Ask ``qbotctl --connect endpoint list`` until it names every robot in ``wanted``,
    the fleet ends, or ``timeout_s`` passes; the ids it named last."""
    deadline = time.monotonic() + timeout_s
    seen: set[str] = set()
    while time.monotonic() < deadline and fleet.poll() is None and not wanted <= seen:
        ctl = subprocess.run(
            [sys.executable, "-m", "qbotd.cli.qbotctl", "--connect", endpoint, "--json", "list"],
            capture_output=True, text=True, timeout=30,
        )  # fmt: skip
        if ctl.returncode == 0:
            seen = set(json.loads(ctl.stdout)["robots"])
        time.sleep(0.2)
    return seen


@pytest.mark.parametrize("flag", [["--record", "f.rrd"], ["--view"], ["--no-telemetry"]])
def test_flags_a_fleet_cannot_honour_are_refused(tmp_path: Path, flag: list[str]) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "qbotd", "sim", "--robots", "2", *flag],
        capture_output=True, text=True, timeout=60, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert f"qbotd sim: {flag[0]} with --robots:" in proc.stderr
    assert not list(tmp_path.iterdir())  # nothing started, nothing written
