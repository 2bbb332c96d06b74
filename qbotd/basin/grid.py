"""The sweep's grid of start poses and what its starts share (from a config, as simulate does).

Axes are inclusive of both ends for x and y (``A + i step`` up to B); a heading range that
covers a whole turn (B - A >= 2 pi) is periodic and leaves B out (it is A again).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drivers.plant import PlantParams
from gains import GainTable
from qbotd.basin.batch import SweepSetup
from qbotd.config import Config, ConfigError
from qbotd.config.corrections import control_params
from qbotd.sim.plant import plant_from_config

__all__ = ["Grid", "UNMODELLED_PLANT_KEYS", "make_grid", "sweep_setup"]

_TURN = 2.0 * math.pi
_EDGE = 1e-9  # relative to the step: an end this close to a grid point is on it

# [plant] keys the sweep does not model (it is deterministic; the floor is the world's)
UNMODELLED_PLANT_KEYS = ("pose_noise_m", "angle_noise_rad", "drop_fraction", "bump_period_s")


@dataclass(frozen=True)
class Grid:
    """The axes of the sweep: x_m, y_m, theta_rad (1-D), and whether theta wraps."""

    x_m: np.ndarray
    y_m: np.ndarray
    theta_rad: np.ndarray
    theta_periodic: bool

    @property
    def shape(self) -> tuple[int, int, int]:
        """(nx, ny, ntheta)."""
        return len(self.x_m), len(self.y_m), len(self.theta_rad)

    def starts(self) -> np.ndarray:
        """Every start as rows of (x, y, theta), x slowest, theta fastest."""
        x, y, th = np.meshgrid(self.x_m, self.y_m, self.theta_rad, indexing="ij")
        return np.stack([x.ravel(), y.ravel(), th.ravel()], axis=1)


def _axis(low: float, high: float, step: float, name: str, *, periodic: bool = False) -> np.ndarray:
    if not (math.isfinite(low) and math.isfinite(high) and low <= high):
        raise ConfigError(f"{name}: must be A,B with A <= B, got {low:g},{high:g}")
    if not step > 0.0:
        raise ConfigError(f"{name}: the step must be > 0, got {step:g}")
    count = math.floor((high - low) / step * (1.0 + _EDGE) + _EDGE) + 1
    if periodic:
        if abs(low + (count - 1) * step - high) > _EDGE * step * count:
            raise ConfigError(
                f"--theta-step: {step:g} rad does not divide the whole turn --theta-range covers"
            )
        count -= 1  # the end of a whole turn is its start
    if count > 2000:
        raise ConfigError(f"{name}: {count} points at step {step:g}; at most 2000")
    return low + step * np.arange(count)


def make_grid(
    x_range: tuple[float, float],
    y_range: tuple[float, float],
    theta_range: tuple[float, float],
    step_m: float,
    theta_step_rad: float,
) -> Grid:
    """The grid over the ranges (ConfigError naming the flag for a bad one)."""
    periodic = theta_range[1] - theta_range[0] >= _TURN * (1.0 - _EDGE)
    if periodic and theta_range[1] - theta_range[0] > _TURN * (1.0 + _EDGE):
        raise ConfigError("--theta-range: at most one whole turn")
    return Grid(
        _axis(*x_range, step_m, "--x-range"),
        _axis(*y_range, step_m, "--y-range"),
        _axis(*theta_range, theta_step_rad, "--theta-range", periodic=periodic),
        periodic,
    )


def sweep_setup(
    config: Config,
    table: GainTable,
    *,
    table_name: str = "",
    dt_s: float = 0.01,
    plant_params: PlantParams | None = None,
) -> SweepSetup:
    """What the starts share, as ``qbotd simulate`` would run them with ``config``: its
    corrections for the table, its limits, its [plant] (or ``plant_params``), its [run]
    and [safety] settings. A [plant] key the sweep does not model, or the online
    estimator, is a ConfigError naming the key."""
    for key in UNMODELLED_PLANT_KEYS:
        if getattr(config.plant, key) != 0.0:
            raise ConfigError(
                f"plant.{key}: the basin sweep is deterministic and does not model it; "
                "set it to 0 (or leave the flag out)"
            )
    if config.online_calibration.enabled:
        raise ConfigError(
            "online_calibration.enabled: the basin sweep does not model the online estimator"
        )
    params = plant_params or plant_from_config(config)
    prompt = params.start_delay_s == 0.0 and params.actuation_latency_s == 0.0
    limit_s = config.run.max_duration_s
    return SweepSetup(
        dt_s=dt_s,
        control=control_params(config.corrections, config.run, table, table_name),
        plant=params,
        start_on="command" if prompt else config.run.start_on,
        motion_threshold_m=config.run.motion_threshold_m,
        motion_timeout_s=config.run.motion_timeout_s,
        run_duration_s=min(table.duration, limit_s) if limit_s > 0.0 else table.duration,
        geofence_m=config.safety.geofence_m,
    )
