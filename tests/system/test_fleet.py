"""``qbotd sim --robots 2`` through the real processes: a router, one world with two
robots (two ptys, one Motive stream with two rigid bodies), two ``qbotd run`` daemons as
zenoh clients of the router, started together and judged on the world's truth."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest


@pytest.mark.system
def test_two_robots_follow_each_other_on_one_circle(tmp_path: Path) -> None:
    base = tmp_path / "base.toml"
    base.write_text("[safety]\nfeedback_timeout_s = 0.5\n")  # a starved simulator is not the point here
    proc = subprocess.run(
        [sys.executable, "-m", "qbotd", "sim", "--robots", "2", "--duration", "2", "--json",
         "--id", "red,blue", "--config", str(base)],
        capture_output=True, text=True, timeout=60, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout)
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
