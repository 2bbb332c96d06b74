"""Latency compensation: the command model against a plant with a known latency, the law on
the predicted pose, its off switch and the believed latency's effect."""

from __future__ import annotations

import math
import random

import pytest

from drivers.hal import Pose2D
from drivers.plant import DiffDrivePlant, PlantParams
from gains import GainTable
from qbotd.bench.filter import tracking_figures
from qbotd.config import ConfigError, parse_config
from qbotd.control.command_history import CommandHistory, arc
from qbotd.control.modes import Mode
from qbotd.control.table_source import builtin_names, open_table
from tests.daemon.conftest import Rig


@pytest.mark.parametrize("latency_s", [0.0, 0.05, 0.2])
def test_the_model_of_the_sent_commands_predicts_the_plant(latency_s: float) -> None:
    # random commands at 100 Hz into a plant with a known actuation latency; from any true
    # pose in the past, the model carries it to the plant's pose at any later moment up to
    # now + latency (the commands acting until then are all sent)
    rng = random.Random(int(latency_s * 1000) + 3)
    dt = 0.01
    plant = DiffDrivePlant(PlantParams(actuation_latency_s=latency_s))
    history = CommandHistory(200)
    truth: list[Pose2D] = []
    n = 600
    commands = [(rng.uniform(-0.3, 0.4), rng.uniform(-2.0, 2.0)) for _ in range(n)]
    for k in range(n):
        truth.append(plant.state().pose)  # at k * dt, before the command of tick k
        v, w = commands[k]
        plant.command_body(v, w)
        history.append(k * dt + latency_s, v, w)
        plant.step(dt)
    future = plant.state().pose  # at n * dt
    for _ in range(200):
        a = rng.randrange(n - 100, n)
        b = rng.randrange(a, n)
        p = truth[a]
        x, y, th = history.move(p.x_m, p.y_m, p.theta_rad, a * dt, b * dt)
        assert (x, y, th) == pytest.approx(
            (truth[b].x_m, truth[b].y_m, truth[b].theta_rad), abs=1e-9
        )
    p = truth[n - 50]
    x, y, th = history.move(p.x_m, p.y_m, p.theta_rad, (n - 50) * dt, n * dt)
    assert (x, y, th) == pytest.approx((future.x_m, future.y_m, future.theta_rad), abs=1e-9)


def test_arc_is_exact_and_the_ring_forgets_the_oldest() -> None:
    x, y, th = arc(0.5, 0.0, math.pi / 2, 0.5, 1.0, dt_s=math.pi)  # half a circle of r = 0.5
    assert (x, y, th) == pytest.approx((-0.5, 0.0, 1.5 * math.pi), abs=1e-12)
    assert arc(0.0, 0.0, 0.0, 1.0, 0.0, dt_s=2.0) == pytest.approx((2.0, 0.0, 0.0))
    history = CommandHistory(3)
    for k in range(10):
        history.append(float(k), 1.0, 0.0)
    assert len(history) == 3
    # before the oldest kept command (t = 7) the model stands still
    assert history.move(0.0, 0.0, 0.0, 1.0, 8.5) == pytest.approx((1.5, 0.0, 0.0))
    with pytest.raises(ValueError, match="capacity"):
        CommandHistory(1)


def test_the_figure_eight_with_latency_holds_with_compensation_only() -> None:
    on = tracking_figures(plant_latency_s=0.2, believed_latency_s=0.2, compensation=True)
    off = tracking_figures(plant_latency_s=0.2, believed_latency_s=0.2, compensation=False)
    print(on, off, sep="\n")
    # measured: on settles at 5.04 s (5.05 s with no latency at all), 0.96 mm RMS
    # cross-track after; off never settles, 26 mm RMS over the last half
    assert on.settle_time_s is not None and on.settle_time_s < 6.0
    assert on.rms_cross_track_m < 0.005
    assert off.settle_time_s is None and off.rms_cross_track_m > 0.015


def test_the_believed_latency_has_an_effect() -> None:
    right = tracking_figures(plant_latency_s=0.2, believed_latency_s=0.2)
    wrong = tracking_figures(plant_latency_s=0.2, believed_latency_s=0.0)
    print(right, wrong, sep="\n")
    assert right.rms_cross_track_m < 0.005 < wrong.rms_cross_track_m
    with pytest.raises(ConfigError, match="control.actuation_latency_s"):
        parse_config({"control": {"actuation_latency_s": 2.0}})


def test_with_no_latency_the_compensation_changes_nothing(table: GainTable) -> None:
    runs = {}
    for compensate in (True, False):
        rig = Rig(table, control__latency_compensation=compensate)
        rig.start()
        rig.run_until_end()
        runs[compensate] = rig
    a, b = (runs[on].capture.ticks for on in (True, False))
    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        assert ra.u == pytest.approx(rb.u, abs=1e-9)
    on, off = runs[True].daemon.summary, runs[False].daemon.summary
    assert on is not None and off is not None
    assert on.settle_time_s == off.settle_time_s and on.samples == off.samples
    # the last tick is judged at the trajectory's end with compensation: the same to rounding
    assert on.path_length_m == pytest.approx(off.path_length_m, abs=1e-9)
    assert on.final_error == pytest.approx(off.final_error, abs=1e-9)


def test_the_law_acts_on_the_predicted_pose_and_the_record_shows_now(table: GainTable) -> None:
    rig = Rig(table, plant=PlantParams(actuation_latency_s=0.1), control__actuation_latency_s=0.1)
    rig.start()
    rig.step(400)
    assert rig.mode() is Mode.RUNNING
    rec = rig.capture.ticks[-1]
    # the record's pose is the estimate now: the plant's pose at the tick's time
    truth = rig.plant.state().pose  # the plant has stepped one tick since
    last = rig.capture.ticks[-2]
    assert rec.pose_age_s == 0.0 and math.isfinite(last.pose_measured[0])
    assert rec.pose_measured == pytest.approx(rec.pose, abs=1e-9)  # no noise, no lag
    assert math.hypot(truth.x_m - rec.pose[0], truth.y_m - rec.pose[1]) < 0.01
    # error is against the nominal at t, not at t + latency
    nominal = table.nominal_floats_at(rec.t_s)[0]
    assert rec.nominal == pytest.approx(nominal)


def test_coasting_keeps_working_and_judges_the_measurements_age(table: GainTable) -> None:
    rig = Rig(table, plant=PlantParams(actuation_latency_s=0.1), control__actuation_latency_s=0.1)
    rig.start()
    rig.step(300)
    rig.pose.blind_until_s = rig.now_s + 0.3
    rig.step(40)
    coasting = [t for t in rig.capture.ticks[-40:] if t.pose_age_s > 0.05]
    assert coasting and rig.mode() is Mode.RUNNING
    # the age is the last measurement's, growing tick by tick; no raw pose while blind
    ages = [t.pose_age_s for t in coasting]
    assert ages == sorted(ages) and ages[-1] > 0.2
    assert all(math.isnan(t.pose_measured[0]) and math.isfinite(t.pose[0]) for t in coasting)
    rig.run_until_end()
    assert rig.mode() is Mode.FINISHED
    assert rig.daemon.summary is not None and rig.daemon.summary.max_position_error_m < 0.11


def test_the_figure_eight_is_a_builtin() -> None:
    assert "figure8_w0.8_T20" in builtin_names()
    table = open_table("builtin:figure8_w0.8_T20")
    assert table.reference.params() == {"half_width_m": 0.8, "period_s": 20.0}
    assert table.duration == pytest.approx(40.0)


def test_the_tick_cost_figure_is_measured_for_each_switch() -> None:
    # speed is not asserted (qbotd.bench.filter prints it); only that each setting runs
    from qbotd.bench.filter import tick_cost_us
    from qbotd.config import Config

    for config in (Config(), Config().replace(control__latency_compensation=False, filter__enabled=False)):
        assert 0.0 < tick_cost_us(config, ticks=300) < 10_000.0


def test_the_lookup_from_the_last_one_equals_a_plain_search() -> None:
    # the ring's walk from its last lookup against a linear search over what it keeps
    rng = random.Random(11)
    history = CommandHistory(40)
    kept: list[tuple[float, float, float, tuple[float, float, float]]] = []
    t = 0.0
    for _ in range(300):
        t += rng.choice([0.0, 0.004, 0.01, 0.03])
        v, w = rng.uniform(-0.5, 0.5), rng.uniform(-3, 3)
        history.append(t, v, w)
        pose = (0.0, 0.0, 0.0) if not kept else arc(*kept[-1][3], kept[-1][1], kept[-1][2], dt_s=t - kept[-1][0])
        kept = [*kept[-39:], (t, v, w, pose)]
        for _ in range(5):
            q = rng.uniform(kept[0][0] - 0.05, t + 0.3)
            before = [k for k in kept if k[0] <= q]
            if not before:
                expected = kept[0][3]
            else:
                e_t, e_v, e_w, e_p = before[-1]
                expected = arc(*e_p, e_v, e_w, dt_s=q - e_t)
            assert history.at(q) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("compensation", [True, False])
def test_a_late_last_tick_is_judged_at_the_trajectorys_end(table: GainTable, compensation: bool) -> None:
    rig = Rig(table, control__latency_compensation=compensation)
    rig.start()
    while rig.daemon.t_s < table.duration - 0.015:
        rig.step()
    rig.plant.step(0.04)  # the last tick wakes 40 ms late (a stall): the robot is 14 mm on
    rig.now_s += 0.04
    rig.run_until_end()
    summary = rig.daemon.summary
    assert summary is not None and rig.mode() is Mode.FINISHED
    final_m = math.hypot(*summary.final_error[:2])
    if compensation:  # the estimate carried back to the end: the run settled
        assert final_m < 0.002 and summary.settle_time_s is not None
    else:  # the raw pose of a late tick against the end's reference
        assert final_m > 0.005
