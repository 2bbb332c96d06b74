"""Property tests of the angle unwrapper: fast spins, dropped frames, start branch."""

from __future__ import annotations

import math
import random

from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.pose.projection import wrap_angle
from drivers.pose.unwrap import AngleUnwrapper

MAX_RATE = 4.0 * math.pi  # 2 revolutions per second


@settings(max_examples=150, deadline=None, derandomize=True)
@given(
    rate=st.floats(-MAX_RATE, MAX_RATE),
    accel=st.floats(-4.0, 4.0),
    start=st.floats(-50.0, 50.0),
    offset=st.floats(-3.0, 3.0),
    noise=st.floats(0.0, 0.02),
    seed=st.integers(0, 2**31),
)
def test_spins_with_dropped_frames_never_slip(
    rate: float, accel: float, start: float, offset: float, noise: float, seed: int
) -> None:
    rng = random.Random(seed)
    unwrapper = AngleUnwrapper(reference_rad=start + offset)
    dt_s = 0.01  # 100 Hz
    for k in range(600):
        t = k * dt_s
        omega = max(-MAX_RATE, min(MAX_RATE, rate + accel * t))
        true_angle = start + rate * t + 0.5 * accel * t * t
        if omega in (-MAX_RATE, MAX_RATE):
            continue  # keep the profile inside 2 rev/s; skipping also acts as dropped frames
        if k > 0 and rng.random() < 0.2:  # 20 % of frames dropped
            continue
        measured = wrap_angle(true_angle + rng.gauss(0.0, noise))
        unwrapped = unwrapper.update(measured, t)
        assert abs(unwrapped - true_angle) < 0.2, (k, unwrapped, true_angle)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(angle=st.floats(-100.0, 100.0), offset=st.floats(-3.1, 3.1))
def test_first_sample_lands_on_the_branch_nearest_the_reference(
    angle: float, offset: float
) -> None:
    unwrapper = AngleUnwrapper(reference_rad=angle + offset)
    assert abs(unwrapper.update(wrap_angle(angle), 0.0) - angle) < 1e-9
    unwrapper.reset(angle + 2 * math.pi + offset)
    assert abs(unwrapper.update(wrap_angle(angle), 5.0) - (angle + 2 * math.pi)) < 1e-9


def test_constant_two_revolutions_per_second_with_bursts_of_drops() -> None:
    rng = random.Random(11)
    for sign in (1.0, -1.0):
        unwrapper = AngleUnwrapper(reference_rad=0.0)
        k = 0
        while k < 3000:
            if k > 10 and rng.random() < 0.05:
                k += rng.randint(1, 8)  # bursts of up to 8 lost frames
            t = k * 0.01
            true_angle = sign * MAX_RATE * t
            assert abs(unwrapper.update(wrap_angle(true_angle), t) - true_angle) < 1e-6
            k += 1
        assert unwrapper.angle_rad is not None and abs(unwrapper.angle_rad) > 100.0


def test_long_gap_is_counted_as_ambiguous() -> None:
    unwrapper = AngleUnwrapper(max_rate_radps=MAX_RATE)
    unwrapper.update(0.0, 0.0)
    unwrapper.update(0.1, 1.0)
    assert unwrapper.ambiguous_gaps == 1
