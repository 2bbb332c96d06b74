"""The truth figures on synthetic tracks with known answers (qbotd.sim.truth)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qbotd.runtime.summary import settle_index, summarise
from qbotd.sim.truth import truth_summary

RADIUS_M, PERIOD_S = 0.5, 9.0
OMEGA = 2.0 * math.pi / PERIOD_S


def circle(t_s: np.ndarray, radius_m: float = RADIUS_M, lag_s: float = 0.0) -> np.ndarray:
    """The counter-clockwise circle from (r, 0), as (N, 3) poses."""
    a = OMEGA * (t_s - lag_s)
    return np.stack([radius_m * np.cos(a), radius_m * np.sin(a), 0.5 * math.pi + a], axis=1)


T = np.arange(0.0, 27.0 + 1e-9, 1.0 / 120.0)  # three laps at the mocap rate


def test_a_wider_circle_is_all_cross_track_and_never_settles() -> None:
    truth = truth_summary(T, circle(T, RADIUS_M + 0.05), circle(T))
    assert truth.truth_settle_time_s is None
    assert truth.truth_rms_cross_track_m == pytest.approx(0.05, rel=1e-9)  # outwards: right
    assert truth.truth_rms_along_track_m == pytest.approx(0.0, abs=1e-12)
    assert truth.truth_max_position_error_m == pytest.approx(0.05, rel=1e-9)
    assert truth.truth_rms_from_s == pytest.approx(13.5, abs=1.0 / 120.0)  # the second half
    assert truth.truth_path_length_m == pytest.approx(3 * 2 * math.pi * 0.55, rel=1e-5)


def test_a_late_robot_is_along_track() -> None:
    lag_s = 0.02  # 7 mm behind at v = 0.349 m/s
    truth = truth_summary(T, circle(T, lag_s=lag_s), circle(T))
    chord_m = 2 * RADIUS_M * math.sin(0.5 * OMEGA * lag_s)
    assert truth.truth_rms_along_track_m == pytest.approx(chord_m * math.cos(0.5 * OMEGA * lag_s))
    assert truth.truth_rms_cross_track_m == pytest.approx(chord_m * math.sin(0.5 * OMEGA * lag_s))
    along_m, cross_m = truth.truth_rms_along_track_m, truth.truth_rms_cross_track_m
    assert along_m is not None and cross_m is not None and along_m > 100 * cross_m


def test_a_decaying_offset_settles_where_it_enters_the_band() -> None:
    nominal = circle(T)
    offset = 0.1 * np.exp(-T)  # inwards, across the heading: 1 cm at ln 10 s
    c, s = np.cos(nominal[:, 2]), np.sin(nominal[:, 2])
    pose = nominal + np.stack([-s * offset, c * offset, np.zeros_like(T)], axis=1)
    pose[:, 2] += 2.0 * math.pi  # a heading a turn away is the same heading
    truth = truth_summary(T, pose, nominal)
    first = int(np.searchsorted(T, math.log(10.0), side="right"))
    assert truth.truth_settle_time_s == pytest.approx(T[first])
    assert truth.truth_rms_from_s == truth.truth_settle_time_s
    assert truth.truth_rms_cross_track_m == pytest.approx(float(np.sqrt(np.mean(offset[first:] ** 2))))
    assert truth.truth_rms_along_track_m == pytest.approx(0.0, abs=1e-12)
    assert truth.truth_max_position_error_m == pytest.approx(0.1)
    unfinished = truth_summary(T, pose, nominal, finished=False)
    assert unfinished.truth_settle_time_s is None  # like settle_time_s: null unless finished
    assert unfinished.truth_rms_cross_track_m is not None


def test_the_settle_definition_is_the_run_summarys() -> None:
    rng = np.random.default_rng(4)
    for _ in range(50):
        n = int(rng.integers(2, 200))
        error = rng.normal(0.0, 1.0, (n, 3)) * [0.01, 0.01, 0.02] * rng.uniform(0.1, 1.5)
        t_s = np.cumsum(rng.uniform(0.005, 0.02, n))
        summary = summarise(t_s, np.zeros((n, 2)), error)
        first = settle_index(np.hypot(error[:, 0], error[:, 1]), error[:, 2])
        assert summary.settle_time_s == (None if first is None else t_s[first])


def test_too_short_a_track_has_no_figures() -> None:
    truth = truth_summary(T[:1], circle(T[:1]), circle(T[:1]))
    assert truth.truth_settle_time_s is None and truth.truth_path_length_m == 0.0
