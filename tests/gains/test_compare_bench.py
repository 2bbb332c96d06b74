"""compare (table and networks against a tighter solve), its CLI, fit-nn's CLI, and bench."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gains import GainTable, load_table
from gains.bench import run_benchmark
from gains.compare import compare, off_grid_times
from gains.nn import load_network

TABLES = Path(__file__).resolve().parents[2] / "gains" / "tables"
SHIPPED_TABLE = TABLES / "circle_r0.5_T9.npz"
SHIPPED_NETWORK = TABLES / "circle_r0.5_T9.nn.npz"


def run(*args: str, module: str = "gains") -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", module, *args], capture_output=True, text=True, timeout=120
    )


def test_off_grid_times_are_seeded_and_never_on_the_grid(default_table: GainTable) -> None:
    times = off_grid_times(default_table, 10_000, seed=3)
    np.testing.assert_array_equal(times, off_grid_times(default_table, 10_000, seed=3))
    assert not np.array_equal(times, off_grid_times(default_table, 10_000, seed=4))
    position = times / default_table.dt_s
    assert (np.abs(position - np.round(position)) > 5e-4).all()
    assert times.min() > 0.0 and times.max() < default_table.duration


def test_table_interpolation_is_exact_to_the_solver(default_table: GainTable) -> None:
    result = compare(default_table, samples=10_000, seed=0)
    assert result.table.max_abs.max() < 1e-6 and result.table_ok
    assert result.table.max_abs.max() < 1e-8  # ~1e-9 in practice
    assert result.network is None and result.network_ok is None
    assert result.table.us_per_call > 0.0


def test_compare_cli_with_the_shipped_networks() -> None:
    proc = run("compare", str(SHIPPED_TABLE), "--nn", str(SHIPPED_NETWORK), "--json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["samples"] == 10_000 and report["table_ok"] and report["network_ok"]
    for name, err in report["network"]["max_abs"].items():
        assert err <= 0.01 * report["range"][name], name
    assert max(report["table"]["max_abs"].values()) < 1e-6


def test_compare_cli_text_and_standalone_entry() -> None:
    proc = run("compare", str(SHIPPED_TABLE), "--samples", "200", module="gains.cli_nn")
    assert proc.returncode == 0, proc.stderr
    assert "K23" in proc.stdout and "us per call" in proc.stdout and "OK" in proc.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["compare", "missing.npz"], "no such gain-table file"),
        (["compare", str(SHIPPED_TABLE), "--nn", str(SHIPPED_TABLE)], "not a gain-network file"),
        (
            ["compare", str(TABLES / "circle_r0.2_T3.6.npz"), "--nn", str(SHIPPED_NETWORK)],
            "another table",
        ),
        (["compare", str(SHIPPED_TABLE), "--samples", "0"], "must be >= 1"),
        (["compare", str(SHIPPED_TABLE), "--seed", "x"], "not an integer"),
    ],
    ids=["no-table", "table-as-network", "other-table", "zero-samples", "bad-seed"],
)
def test_compare_cli_bad_input_exits_2(args: list[str], message: str) -> None:
    proc = run(*args)
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr


def test_fit_nn_cli_smoke(tmp_path: Path) -> None:
    out = tmp_path / "n.nn.npz"
    proc = run(
        "fit-nn",
        str(SHIPPED_TABLE),
        "--out",
        str(out),
        "--epochs",
        "5",
        "--restarts",
        "1",
        "--stride",
        "20",
        "--seed",
        "2",
    )
    assert proc.returncode in (0, 1), proc.stderr
    assert proc.stderr.count("fit-nn: K") == 6 and "restart 1" in proc.stderr
    assert "wrote" in proc.stdout and "% of range" in proc.stdout
    network = load_network(out)
    network.check_matches(load_table(SHIPPED_TABLE))
    assert network.meta["training"]["seed"] == 2 and "--epochs 5" in network.meta["command"]
    again = tmp_path / "again.nn.npz"
    proc = run(
        "fit-nn",
        str(SHIPPED_TABLE),
        "--out",
        str(again),
        "--epochs",
        "5",
        "--restarts",
        "1",
        "--stride",
        "20",
        "--seed",
        "2",
        "--quiet",
        "--json",
    )
    assert proc.returncode in (0, 1) and proc.stderr == ""
    assert json.loads(proc.stdout)["seed"] == 2
    assert load_network(again).params.tobytes() == network.params.tobytes()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["missing.npz"], "no such gain-table file"),
        ([str(SHIPPED_NETWORK)], "not a gain-table file"),
        ([str(SHIPPED_TABLE), "--seed", "-1"], "must be >= 0"),
        ([str(SHIPPED_TABLE), "--target", "2"], "in (0, 1)"),
        ([str(SHIPPED_TABLE), "--epochs", "nan"], "not an integer"),
    ],
    ids=["no-table", "network-as-table", "negative-seed", "target", "nan-epochs"],
)
def test_fit_nn_cli_bad_input_exits_2_and_writes_nothing(
    tmp_path: Path, args: list[str], message: str
) -> None:
    out = tmp_path / "n.nn.npz"
    proc = run("fit-nn", *args, "--out", str(out))
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    assert not out.exists()


def test_fit_nn_refuses_a_directory_or_the_input_as_output(tmp_path: Path) -> None:
    proc = run("fit-nn", str(SHIPPED_TABLE), "--out", str(tmp_path))
    assert proc.returncode == 2 and "is a directory" in proc.stderr
    copy = tmp_path / "t.npz"
    copy.write_bytes(SHIPPED_TABLE.read_bytes())
    proc = run("fit-nn", str(copy), "--out", str(copy))
    assert proc.returncode == 2 and "input table" in proc.stderr
    assert copy.read_bytes() == SHIPPED_TABLE.read_bytes()


def test_benchmark_measures_both_figures() -> None:
    result = run_benchmark(runs=1, calls=2_000)
    assert len(result.build_runs_s) == 1 and 0.0 < result.build_median_s < 60.0
    assert 0.0 < result.gain_at_us < 10_000.0


def test_bench_cli(tmp_path: Path) -> None:
    proc = run("bench", "--runs", "1", "--calls", "1000", "--json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["build_goal_s"] == 1.0 and report["gain_at_goal_us"] == 20.0
    assert {"build_median_s", "gain_at_us", "build_ok", "gain_at_ok"} <= set(report)
    text = run("bench", "--runs", "1", "--calls", "1000")
    assert text.returncode == 0 and "goal < 1 s" in text.stdout and "goal < 20 us" in text.stdout
    bad = run("bench", "--runs", "0")
    assert bad.returncode == 2 and "must be >= 1" in bad.stderr
