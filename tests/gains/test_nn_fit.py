"""Fitting fast enough to use: one-thread BLAS workers, the goal on a small case, the
midpoint check set, and (timing) the 40 s figure-eight within a minute."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from gains import FigureEight, GainTable, build_table, save_table
from gains.compare import compare
from gains.nn import ACCEPT_FRACTION, entry_scales, load_network
from gains.nnfit import FitOptions, training_data
from gains.nnpool import fit_networks_parallel


def test_training_check_values_are_the_table_at_its_midpoints(default_table: GainTable) -> None:
    for index in (0, 5):
        data = training_data(default_table, index, 7)
        mids = (data.x_check + 1.0) * default_table.duration / 2.0
        direct = np.array([default_table.gain_at(float(t)).reshape(6)[index] for t in mids])
        scales = entry_scales(default_table.gains)
        values = scales.center[index] + 0.5 * scales.scale[index] * data.y_check
        np.testing.assert_allclose(values, direct, rtol=0, atol=1e-12)
        assert len(data.x) == len(range(0, len(default_table.times), 7))


def test_workers_give_the_same_networks_whatever_their_number(default_table: GainTable) -> None:
    options = FitOptions(seed=3, epochs=10, max_restarts=2, stride=20, target_fraction=1e-9)
    seen: list[str] = []
    one = fit_networks_parallel(default_table, options, lambda p: seen.append(p.entry), jobs=1)
    two = fit_networks_parallel(default_table, options, jobs=2)
    assert one.params.tobytes() == two.params.tobytes()
    assert sorted(seen) == sorted(["K11", "K12", "K13", "K21", "K22", "K23"] * 2)
    assert one.meta["training"]["jobs"] == 1 and two.meta["training"]["jobs"] == 2


def test_fit_reaches_the_goal_on_a_small_figure_eight() -> None:
    """One 20 s lap at dt 0.05 s, 400 epochs: measured 7.4 s on 2 busy cores, worst entry
    0.27 % of its range; the bound below is only a sanity bound."""
    table = build_table(FigureEight(0.6, 20.0), duration_s=20.0, dt_s=0.05)
    began = time.monotonic()
    network = fit_networks_parallel(table, FitOptions(epochs=400, target_fraction=0.01))
    assert time.monotonic() - began < 300.0
    entries = network.meta["training"]["entries"]
    assert max(e["max_error_fraction_of_range"] for e in entries) <= ACCEPT_FRACTION
    # Independently of the fit's own check: against a dense solve at random times.
    result = compare(table, network, samples=2000, seed=4)
    assert result.network_ok


@pytest.mark.timing
def test_the_40_s_figure_eight_reaches_the_goal_within_a_minute(tmp_path: Path) -> None:
    """The issue's case with every default. Measured beside three other helpers' tests on
    2 cores (load 3.6 to 4.7): 8.2, 8.7, 11.7, 24.6, 28.0 s for seeds 0..4."""
    path = tmp_path / "f8.npz"
    save_table(build_table(FigureEight(0.6, 20.0), duration_s=40.0, dt_s=0.01), path)
    out = tmp_path / "f8.nn.npz"
    began = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "gains", "fit-nn", str(path), "--out", str(out), "--json"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    elapsed_s = time.monotonic() - began
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["ok"] and max(report["max_error_fraction_of_range"].values()) <= 0.01
    assert elapsed_s < 60.0, elapsed_s
    assert load_network(out).meta["training"]["stride"] == 8
