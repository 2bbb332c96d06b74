"""``qbotd simulate`` against an independent simulation of the same control law (Table 2).

The independent side shares nothing with the daemon but the law itself: its gains come
from a separate dense Riccati solve (not the table), its plant from a classical RK4 (not the
exact arc of drivers.plant), its nominal from the closed form, and its settle time from
its own code. Both sample the law every 10 ms and hold it (as the robot does).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drivers.hal import Pose2D
from gains import Circle, GainTable, build_table
from gains.riccati import dense_gain
from qbotd.config import ConfigError, parse_config
from qbotd.control.table_source import open_table
from qbotd.sim.inprocess import MAX_DT_S, MIN_DT_S, simulate

CASES = [
    ("circle_r0.5_T9", 0.5, 9.0, 0.4),
    ("circle_r0.5_T9", 0.5, 9.0, 0.6),
    ("circle_r0.5_T18", 0.5, 18.0, 0.4),
    ("circle_r0.2_T3.6", 0.2, 3.6, 0.24),
    ("circle_r1.0_T18", 1.0, 18.0, 0.9),
    ("circle_r1.25_T22", 1.25, 22.0, 1.0),
]


def rk4_hold(state: np.ndarray, v: float, omega: float, dt: float, substeps: int = 4) -> np.ndarray:
    """Classical RK4 on the unicycle with the input held over the step."""

    def f(s: np.ndarray) -> np.ndarray:
        return np.array([v * math.cos(s[2]), v * math.sin(s[2]), omega])

    h = dt / substeps
    for _ in range(substeps):
        k1 = f(state)
        k2 = f(state + 0.5 * h * k1)
        k3 = f(state + 0.5 * h * k2)
        k4 = f(state + h * k3)
        state = state + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return state


def independent_settle_time(radius: float, period: float, x_start: float, duration: float, dt: float = 0.01) -> float | None:
    table = open_table(f"builtin:circle_r{radius}_T{period:g}")
    gain = dense_gain(table.reference, table.weights, duration_s=duration)
    w = 2 * math.pi / period
    n = round(duration / dt)
    times = np.arange(n + 1, dtype=np.float64) * dt
    gains = gain(times)
    state = np.array([x_start, 0.0, math.pi / 2])
    ok = np.zeros(n + 1, dtype=bool)
    for k, t in enumerate(times):
        nominal = np.array([radius * math.cos(w * t), radius * math.sin(w * t), math.pi / 2 + w * t])
        e = state - nominal
        ok[k] = math.hypot(e[0], e[1]) < 0.01 and abs(e[2]) < 0.02
        if k == n:
            break
        v, omega = np.array([radius * w, w]) - gains[k] @ e
        fastest = abs(v) + 0.5 * 0.235 * abs(omega)
        if fastest > 0.7:
            v, omega = v * 0.7 / fastest, omega * 0.7 / fastest
        state = rk4_hold(state, v, omega, dt)
    if not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return float(times[bad[-1] + 1]) if bad.size else 0.0


@pytest.mark.parametrize(("name", "radius", "period", "x_start"), CASES, ids=[f"{c[0]}-x{c[3]}" for c in CASES])
def test_simulate_matches_independent_simulation(name: str, radius: float, period: float, x_start: float) -> None:
    table = open_table(f"builtin:{name}")
    result = simulate(table, Pose2D(x_start, 0.0, math.pi / 2))
    assert result.mode == "finished" and result.summary is not None
    ours = result.summary.settle_time_s
    theirs = independent_settle_time(radius, period, x_start, table.duration)
    assert ours is not None and theirs is not None
    assert abs(ours - theirs) <= 0.05, (ours, theirs)


def test_simulate_cli_json_and_refusal() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "qbotd", "simulate", "--table", "builtin:circle_r0.5_T9", "--x0", "0.4,0,1.5708", "--json"],
        capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    for key in ("settle_time_s", "rms_position_error_m", "max_position_error_m", "path_length_m", "final_error", "duration_s"):
        assert key in summary
    assert summary["settle_time_s"] < 6.0 and len(summary["final_error"]) == 3
    proc = subprocess.run(
        [sys.executable, "-m", "qbotd", "simulate", "--table", "builtin:circle_r0.5_T9", "--x0", "2,0,0"],
        capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode == 1 and "outside the safe start region" in proc.stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--table", "builtin:nope", "--x0", "0.4,0,1.57"], "no such gain-table file"),
        (["--table", "builtin:circle_r0.5_T9", "--x0", "0.4,0"], "expected X,Y,THETA"),
        (["--table", "builtin:circle_r0.5_T9", "--x0", "0.4,0,nan"], "finite"),
        (["--table", "builtin:circle_r0.5_T9", "--x0", "0.4,0,1", "--dt", "-1"], "must be in [0.001, 0.1] s"),
    ],
    ids=["missing-table", "short-pose", "nan-pose", "negative-dt"],
)
def test_simulate_bad_arguments_exit_2(args: list[str], message: str) -> None:
    proc = subprocess.run([sys.executable, "-m", "qbotd", "simulate", *args], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and "Traceback" not in proc.stderr


@pytest.fixture(scope="module")
def short_table() -> GainTable:
    """The thesis circle over 6 s: long enough to settle, quick to simulate."""
    return build_table(Circle(0.5, 9.0), duration_s=6.0, dt_s=0.01)


@pytest.mark.parametrize("dt", ["1e-7", "0.0009", "0.11", "10"])
def test_simulate_dt_is_bounded(short_table: GainTable, dt: str) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "qbotd", "simulate", "--table", "builtin:circle_r0.5_T9", "--dt", dt],
        capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode == 2, proc.stderr
    assert f"argument --dt: must be in [0.001, 0.1] s, got '{dt}'" in proc.stderr
    with pytest.raises(ConfigError, match=r"dt: must be in \[0\.001, 0\.1\] s"):
        simulate(short_table, None, dt_s=float(dt))


def test_simulate_dt_bounds_are_usable(short_table: GainTable) -> None:
    for dt in (MIN_DT_S, MAX_DT_S):
        assert simulate(short_table, None, dt_s=dt).mode == "finished"


def run_with(table: GainTable, plant: dict[str, object], x0: Pose2D | None = None) -> dict[str, object]:
    result = simulate(table, x0, config=parse_config({"plant": plant}))
    assert result.summary is not None, result.reason
    return result.summary.to_dict()


@pytest.mark.parametrize(
    "plant",
    [
        {"forward_speed_scale": 1.2},
        {"actuation_latency_s": 0.1},
        {"start_delay_s": 0.5},
        {"pose_noise_m": 0.003},
        {"start_pose": [0.6, 0.0, math.pi / 2]},
    ],
    ids=lambda p: next(iter(p)),
)
def test_every_plant_key_has_an_effect(short_table: GainTable, plant: dict[str, object]) -> None:
    baseline = run_with(short_table, {})
    changed = run_with(short_table, plant)
    assert changed["rms_position_error_m"] != baseline["rms_position_error_m"] or (
        changed["max_position_error_m"] != baseline["max_position_error_m"]
    ), plant


def test_plant_seed_and_start_pose_behave(short_table: GainTable) -> None:
    noisy = {"pose_noise_m": 0.003}
    assert run_with(short_table, {**noisy, "seed": 1}) == run_with(short_table, {**noisy, "seed": 1})
    assert run_with(short_table, {**noisy, "seed": 1}) != run_with(short_table, {**noisy, "seed": 2})
    start = [0.6, 0.0, math.pi / 2]
    assert run_with(short_table, {"start_pose": start}) == run_with(short_table, {}, Pose2D(*start))
    # an explicit x0 wins over plant.start_pose
    assert run_with(short_table, {"start_pose": start}, Pose2D(0.4, 0.0, math.pi / 2)) == run_with(short_table, {})


def test_simulate_cli_applies_the_plant_section(tmp_path: Path) -> None:
    config = tmp_path / "plant.toml"
    config.write_text("[plant]\nstart_pose = [0.6, 0.0, 1.5707963267948966]\nforward_speed_scale = 1.1\n")
    args = [sys.executable, "-m", "qbotd", "simulate", "--table", "builtin:circle_r0.5_T9", "--json"]
    plain = subprocess.run([*args, "--x0", "0.6,0,1.5707963267948966"], capture_output=True, text=True, timeout=60)
    applied = subprocess.run([*args, "--config", str(config)], capture_output=True, text=True, timeout=60)
    assert plain.returncode == 0 and applied.returncode in (0, 1), applied.stderr
    ours, theirs = json.loads(applied.stdout), json.loads(plain.stdout)
    assert ours["max_position_error_m"] == pytest.approx(theirs["max_position_error_m"], abs=0.01)  # same start
    assert ours["rms_position_error_m"] != theirs["rms_position_error_m"]  # a faster plant
