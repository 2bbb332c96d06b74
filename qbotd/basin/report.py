"""One basin sweep end to end: grid, sweep, region file, picture, and the figures.

The figures (``qbotd basin --json``): starts, converged, admitted under the config's
[start_gate] criterion, the settle-time range, how many starts reverse or saturate beyond
the criterion, and today's ellipse gate on the same grid: how many starts it admits, how
many of those reverse or saturate beyond the criterion, how many the region refuses.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from gains import GainTable
from qbotd.basin.grid import make_grid, sweep_setup
from qbotd.basin.picture import write_png
from qbotd.basin.sweep import ProgressCallback, default_jobs, sweep
from qbotd.config import Config
from qbotd.control.start_gate import start_refusal
from qbotd.control.start_region import Criterion, save_region, table_fingerprint

__all__ = ["basin_report", "criterion_of"]


def criterion_of(config: Config) -> Criterion:
    """The admission criterion of the config's [start_gate]."""
    g = config.start_gate
    return Criterion(g.max_settle_s, g.max_reversing_fraction, g.max_saturated_fraction)


def basin_report(
    table: GainTable,
    config: Config,
    *,
    table_name: str,
    ranges: tuple[tuple[float, float], tuple[float, float], tuple[float, float]],
    steps: tuple[float, float],
    dt_s: float,
    jobs: int | None,
    prefix: str,
    progress: ProgressCallback | None = None,
) -> dict[str, Any]:
    """Sweep, write ``prefix``.png and ``prefix``.npz, and return the figures."""
    grid = make_grid(ranges[0], ranges[1], ranges[2], steps[0], steps[1])
    setup = sweep_setup(config, table, table_name=table_name, dt_s=dt_s)
    result = sweep(table, grid, setup, jobs=jobs or default_jobs(), progress=progress)
    r = result.results()
    criterion = criterion_of(config)
    admitted = criterion.admitted(r)
    axes = (grid.x_m, grid.y_m, grid.theta_rad)
    region_path, png_path = Path(f"{prefix}.npz"), Path(f"{prefix}.png")
    described = {
        "dt_s": dt_s,
        "control": dataclasses.asdict(setup.control),
        "plant": dataclasses.asdict(setup.plant),
        "start_on": setup.start_on,
        "geofence_m": list(setup.geofence_m),
    }
    save_region(
        region_path,
        axes=axes,
        theta_periodic=grid.theta_periodic,
        results=r,
        table=table_name,
        fingerprint=table_fingerprint(table),
        criterion=criterion,
        setup=described,
    )
    profile = table.reference.profile(np.linspace(0.0, table.duration, 400))
    width, height = write_png(
        png_path,
        axes,
        r,
        criterion,
        title=f"start region of {table_name}",
        path_xy=np.stack([profile.x_m, profile.y_m], axis=1),
    )
    ellipse = _ellipse(
        table, config, grid.starts(), admitted=admitted.ravel(), r=r, criterion=criterion
    )
    settle = r["settle_time_s"][r["converged"]]
    return {
        "table": table_name,
        "starts": int(admitted.size),
        "grid": list(grid.shape),
        "converged": int(r["converged"].sum()),
        "admitted": int(admitted.sum()),
        "settle_time_s_min": float(settle.min()) if settle.size else None,
        "settle_time_s_max": float(settle.max()) if settle.size else None,
        "reversing_beyond": int((r["reversing_fraction"] > criterion.max_reversing_fraction).sum()),
        "saturated_beyond": int((r["saturated_fraction"] > criterion.max_saturated_fraction).sum()),
        "criterion": dataclasses.asdict(criterion),
        "ellipse": ellipse,
        "elapsed_s": result.elapsed_s,
        "jobs": result.jobs,
        "plant": described["plant"],
        "png": str(png_path),
        "png_size": [width, height],
        "region": str(region_path),
    }


def _ellipse(
    table: GainTable,
    config: Config,
    starts: np.ndarray,
    *,
    admitted: np.ndarray,
    r: dict[str, np.ndarray],
    criterion: Criterion,
) -> dict[str, int]:
    """Today's ellipse gate on the same starts, beside the measured region."""
    gate = dataclasses.replace(config.start_gate, kind="ellipse")
    ok = np.array([start_refusal(tuple(s), table, gate) is None for s in starts.tolist()])
    rev = r["reversing_fraction"].ravel() > criterion.max_reversing_fraction
    sat = r["saturated_fraction"].ravel() > criterion.max_saturated_fraction
    return {
        "admitted": int(ok.sum()),
        "reversing": int((ok & rev).sum()),
        "saturated": int((ok & sat).sum()),
        "refused_by_region": int((ok & ~admitted).sum()),
    }
