"""Figures of the pose filter and the latency compensation: ``python -m qbotd.bench.filter``.

- ``filter_figures``: the filter on the in-process plant with known noise and injected
  glitches, driven open loop by varying commands through a known actuation latency: RMS of
  the estimate's error against the raw measurement's, and its lag on the moving robot
  (the mean along-track error over the speed), beside a plain exponential average tuned
  to the same position noise (the simple way, which lags).
- ``tracking_figures``: the daemon on a table against the plant with an actuation latency,
  compensation on and off: settle time and RMS cross-track error (across the reference's
  heading) after settling, or over the last half when it never settles.
- ``tick_cost_us``: the daemon's per-tick CPU on the plant, for each switch setting.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import random
import time
from collections.abc import Sequence
from dataclasses import dataclass

from drivers.hal import Pose2D
from drivers.plant import DiffDrivePlant, PlantParams
from drivers.plant_driver import PlantBase, PlantPoseSource
from qbotd.config import Config
from qbotd.config.filter import FilterSection
from qbotd.control.command_history import CommandHistory
from qbotd.control.modes import ACTIVE_MODES
from qbotd.control.pose_filter import PoseFilter
from qbotd.control.table_source import open_table
from qbotd.runtime.daemon import Daemon, Request
from qbotd.runtime.records import Event, TickRecord

__all__ = ["FilterFigures", "TrackingFigures", "filter_figures", "tick_cost_us", "tracking_figures"]

FIGURE8 = "builtin:figure8_w0.8_T20"
FIGURE8_X0 = Pose2D(0.1, -0.1, math.pi / 4)


@dataclass(frozen=True)
class FilterFigures:
    """Errors against the true pose (m, rad) and lags (s); ema_*: the exponential average
    with the filter's steady gain (the simple way). raw_position_rms_m: the noise alone;
    the others include the glitch frames."""

    raw_position_rms_m: float
    position_rms_m: float
    raw_angle_rms_rad: float
    angle_rms_rad: float
    lag_s: float
    ema_position_rms_m: float
    ema_lag_s: float
    glitches_injected: int
    glitches_skipped: int
    max_position_error_m: float


def filter_figures(
    *,
    noise_m: float = 0.001,
    noise_rad: float = 0.0087,
    glitch_every: int = 100,
    glitch_m: float = 0.2,
    latency_s: float = 0.1,
    speed_scale: float = 1.0,
    seconds: float = 60.0,
    dt_s: float = 0.01,
    section: FilterSection | None = None,
    seed: int = 1,
) -> FilterFigures:
    """The filter's figures on a robot driving a varying path (glitch: one frame ``glitch_m``
    off every ``glitch_every`` frames; speed_scale: the robot's, unknown to the model)."""
    rng = random.Random(seed)
    section = section or FilterSection(position_noise_m=noise_m, angle_noise_rad=noise_rad)
    plant = DiffDrivePlant(
        PlantParams(actuation_latency_s=latency_s, forward_speed_scale=speed_scale)
    )
    history = CommandHistory(int((latency_s + 1.0) / dt_s) + 8)
    filt = PoseFilter(section, history)
    alpha = 0.0
    ema = (0.0, 0.0)
    sums = [0.0] * 6  # raw pos, filtered pos, raw ang, filtered ang, ema pos, raw count
    along = along_ema = speed = 0.0
    worst = 0.0
    injected, n, steps = 0, 0, int(seconds / dt_s)
    for k in range(steps):
        t = k * dt_s
        v, w = 0.25 + 0.1 * math.sin(0.3 * t), 0.8 * math.cos(0.2 * t)
        plant.command_body(v, w)
        history.append(t + latency_s, v, w)
        truth = plant.step(dt_s).pose
        x = truth.x_m + rng.gauss(0.0, noise_m)
        y = truth.y_m + rng.gauss(0.0, noise_m)
        th = truth.theta_rad + rng.gauss(0.0, noise_rad)
        glitch = bool(glitch_every) and k % glitch_every == glitch_every // 2
        if glitch:
            x, injected = x + glitch_m, injected + 1
        filt.update(x, y, th, t + dt_s)
        if k == 0:
            # the exponential average whose noise matches the filter's steady state
            k_pos = _steady_gain(section.model_speed_error_mps * dt_s, noise_m)
            alpha, ema = k_pos, (x, y)
        else:
            ema = (ema[0] + alpha * (x - ema[0]), ema[1] + alpha * (y - ema[1]))
        if k < steps // 10:
            continue  # past the start
        c, s = math.cos(truth.theta_rad), math.sin(truth.theta_rad)
        ex, ey = filt.x_m - truth.x_m, filt.y_m - truth.y_m
        mx, my = ema[0] - truth.x_m, ema[1] - truth.y_m
        if not glitch:  # the raw figure is the noise alone
            sums[5] += 1.0
            sums[0] += (x - truth.x_m) ** 2 + (y - truth.y_m) ** 2
        sums[1] += ex * ex + ey * ey
        sums[2] += (th - truth.theta_rad) ** 2
        sums[3] += (filt.theta_rad - truth.theta_rad) ** 2
        sums[4] += mx * mx + my * my
        worst = max(worst, math.hypot(ex, ey))
        along += c * ex + s * ey
        along_ema += c * mx + s * my
        speed += speed_scale * v
        n += 1
    return FilterFigures(
        raw_position_rms_m=math.sqrt(sums[0] / sums[5]),
        position_rms_m=math.sqrt(sums[1] / n),
        raw_angle_rms_rad=math.sqrt(sums[2] / n),
        angle_rms_rad=math.sqrt(sums[3] / n),
        lag_s=-along / speed,
        ema_position_rms_m=math.sqrt(sums[4] / n),
        ema_lag_s=-along_ema / speed,
        glitches_injected=injected,
        glitches_skipped=filt.glitches,
        max_position_error_m=worst,
    )


def _steady_gain(q_std: float, r_std: float) -> float:
    lam = (q_std / r_std) ** 2
    return 0.5 * (-lam + math.sqrt(lam * lam + 4.0 * lam))


@dataclass(frozen=True)
class TrackingFigures:
    """One run: settle time (None: never), RMS cross-track after settling (else over the
    last half), and the command's and the plant's latency."""

    compensation: bool
    plant_latency_s: float
    believed_latency_s: float
    settle_time_s: float | None
    rms_cross_track_m: float
    max_cross_track_after_m: float


class _Collect:
    def __init__(self) -> None:
        self.ticks: list[TickRecord] = []

    def record_tick(self, rec: TickRecord) -> None:
        self.ticks.append(rec)

    def record_event(self, ev: Event) -> None:
        """Not needed."""


def _run(config: Config, table_spec: str, x0: Pose2D, dt_s: float) -> tuple[Daemon, _Collect]:
    table = open_table(table_spec)
    p = config.plant
    plant = DiffDrivePlant(
        PlantParams(
            forward_speed_scale=p.forward_speed_scale, actuation_latency_s=p.actuation_latency_s
        ),
        pose=x0,
    )
    now = [0.0]
    base = PlantBase(plant, lambda: now[0])
    source = PlantPoseSource(plant, noise_m=p.pose_noise_m, seed=p.seed, clock=lambda: now[0])
    config = config.replace(daemon__rate_hz=1.0 / dt_s, daemon__busy_wait_s=0.0)
    sink = _Collect()
    daemon = Daemon(config, table, base, source, outputs=[sink])
    refused = daemon.apply_now(Request("start"), 0.0)
    if refused is not None:
        raise RuntimeError(refused)
    limit = int((table.duration + config.run.motion_timeout_s + 1.0) / dt_s) + 2
    for k in range(limit):
        now[0] = k * dt_s
        daemon.tick(now[0])
        if daemon.mode not in ACTIVE_MODES:
            break
        plant.step(dt_s)
    return daemon, sink


def tracking_figures(
    *,
    plant_latency_s: float = 0.2,
    believed_latency_s: float = 0.2,
    compensation: bool = True,
    table: str = FIGURE8,
    x0: Pose2D = FIGURE8_X0,
    dt_s: float = 0.01,
) -> TrackingFigures:
    """The daemon on ``table`` against the in-process plant (``qbotd simulate``'s loop)."""
    config = Config().replace(
        plant__actuation_latency_s=plant_latency_s,
        control__actuation_latency_s=believed_latency_s,
        control__latency_compensation=compensation,
    )
    daemon, sink = _run(config, table, x0, dt_s)
    settle = daemon.summary.settle_time_s if daemon.summary is not None else None
    running = [r for r in sink.ticks if r.mode in ("running", "finished")]
    t_from = settle if settle is not None else 0.5 * running[-1].t_s
    cross = [
        -math.sin(r.nominal[2]) * r.error[0] + math.cos(r.nominal[2]) * r.error[1]
        for r in running
        if r.t_s >= t_from
    ]
    return TrackingFigures(
        compensation=compensation,
        plant_latency_s=plant_latency_s,
        believed_latency_s=believed_latency_s,
        settle_time_s=settle,
        rms_cross_track_m=math.sqrt(sum(c * c for c in cross) / len(cross)),
        max_cross_track_after_m=max(abs(c) for c in cross),
    )


def tick_cost_us(config: Config, *, ticks: int = 3000, dt_s: float = 0.01) -> float:
    """Mean CPU of one ``Daemon.tick`` on the default circle against the plant, us."""
    table = open_table("builtin:circle_r0.5_T9")
    start = Pose2D(0.4, 0.0, math.pi / 2)
    plant = DiffDrivePlant(pose=start)
    now = [0.0]
    base = PlantBase(plant, lambda: now[0])
    daemon = Daemon(config, table, base, PlantPoseSource(plant, clock=lambda: now[0]))
    spent = 0.0
    for k in range(ticks):
        now[0] = k * dt_s
        if daemon.mode not in ACTIVE_MODES:
            plant.reset(start)
            daemon.apply_now(Request("start"), now[0])
        begin = time.process_time()
        daemon.tick(now[0])
        spent += time.process_time() - begin
        plant.step(dt_s)
    return 1e6 * spent / ticks


def main(argv: Sequence[str] | None = None) -> int:
    """Print the figures (``--json``: one JSON object)."""
    parser = argparse.ArgumentParser(prog="python -m qbotd.bench.filter", description=__doc__)
    parser.add_argument("--json", action="store_true", help="one JSON object")
    args = parser.parse_args(argv)
    base = Config()
    out = {
        "filter": dataclasses.asdict(filter_figures()),
        "filter_speed_scale_1.2": dataclasses.asdict(filter_figures(speed_scale=1.2)),
        "figure8_latency_0.2": [
            dataclasses.asdict(tracking_figures(compensation=on)) for on in (True, False)
        ],
        "tick_cpu_us": {
            "compensation+filter": tick_cost_us(base),
            "filter only": tick_cost_us(base.replace(control__latency_compensation=False)),
            "neither": tick_cost_us(
                base.replace(control__latency_compensation=False, filter__enabled=False)
            ),
        },
    }
    if args.json:
        print(json.dumps(out))
        return 0
    for key, value in out.items():
        print(f"{key}: {value}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
