"""LoopStats: percentiles against numpy on seeded random data, ring wrap-around, drift."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qbotd.runtime.loop_stats import LoopStats


def nearest_rank(samples: np.ndarray, percent: float) -> float:
    """The textbook nearest-rank percentile: the ceil(p/100 n)-th smallest sample."""
    ordered = np.sort(samples)
    return float(ordered[max(0, math.ceil(percent / 100.0 * len(ordered)) - 1)])


@pytest.mark.parametrize("n", [1, 17, 999, 6000, 14_321])
def test_percentiles_match_numpy_over_the_window(n: int) -> None:
    rng = np.random.default_rng(1234 + n)
    lateness = rng.exponential(150e-6, n)
    compute = rng.gamma(2.0, 300e-6, n)
    stats = LoopStats(100.0, window_s=60.0)  # 6000 samples
    for i in range(n):
        stats.record(float(lateness[i]), float(compute[i]), 10.0 + i * 0.01, 0, 0)
    snap = stats.snapshot()
    window = min(n, 6000)
    lat_w, comp_w = lateness[n - window :], compute[n - window :]
    assert snap.ticks == n and snap.window_ticks == window
    # nearest rank: the percentiles are samples some tick really had
    assert snap.lateness_p50_s == nearest_rank(lat_w, 50) and snap.lateness_p50_s in lat_w
    assert snap.lateness_p99_s == nearest_rank(lat_w, 99) and snap.lateness_p99_s in lat_w
    assert snap.compute_p50_s == nearest_rank(comp_w, 50)
    assert snap.compute_p99_s == nearest_rank(comp_w, 99)
    # Maxima cover the whole run, not only the window.
    assert snap.lateness_max_s == pytest.approx(lateness.max())
    assert snap.compute_max_s == pytest.approx(compute.max())
    assert np.array_equal(stats.lateness_window(), lat_w)
    assert np.array_equal(stats.compute_window(), comp_w)


def test_empty_snapshot_is_nan_not_an_error() -> None:
    snap = LoopStats(100.0).snapshot()
    assert snap.ticks == 0 and math.isnan(snap.lateness_p99_s) and math.isnan(snap.drift_s)
    assert math.isnan(snap.rate_hz_measured)


def test_drift_of_a_naive_schedule_grows_and_an_absolute_one_does_not() -> None:
    absolute, naive = LoopStats(100.0), LoopStats(100.0)
    woke = 0.0
    for k in range(1000):
        absolute.record(1e-4, 2e-3, k * 0.01 + 1e-4, 0, 0)
        naive.record(1e-4, 2e-3, woke, 0, 0)
        woke += 0.01 + 2e-3 + 1e-4  # sleeps a whole period after its work
    assert absolute.snapshot().drift_s == pytest.approx(1e-4)
    assert naive.snapshot().drift_s == pytest.approx(999 * 2.1e-3 + 1e-4)
    assert naive.snapshot().rate_hz_measured == pytest.approx(1 / 0.0121)


def test_skipped_slots_count_in_the_ideal_schedule() -> None:
    stats = LoopStats(100.0)
    stats.record(0.0, 1e-3, 0.0, 0, 0)
    stats.record(0.0, 1e-3, 0.03, 2, 1)  # two deadlines skipped in between
    snap = stats.snapshot()
    assert snap.skipped == 2 and snap.overruns == 1 and snap.drift_s == pytest.approx(0.0)


def test_reset_forgets() -> None:
    stats = LoopStats(100.0)
    stats.record(1.0, 1.0, 0.0, 3, 3)
    stats.reset()
    stats.record(1e-4, 1e-4, 5.0, 0, 0)
    snap = stats.snapshot()
    assert snap.ticks == 1 and snap.lateness_max_s == pytest.approx(1e-4) and snap.overruns == 0


@pytest.mark.parametrize(("rate_hz", "window_s"), [(0.0, 1.0), (100.0, 0.0), (math.nan, 1.0)])
def test_bad_arguments_rejected(rate_hz: float, window_s: float) -> None:
    with pytest.raises(ValueError, match="must be positive"):
        LoopStats(rate_hz, window_s=window_s)
