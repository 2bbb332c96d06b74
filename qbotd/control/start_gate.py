"""The start gate: a run may start only inside the region where the linear controller is safe.

The thesis found by trial that starts inside an ellipse with semi-axes 3r/2 (x) and r (y)
around the circle's centre, with any heading in (-pi/2, 3pi/2) at (r, 0), converge. The
default gate is that ellipse for circles, and a 0.3 m disc around x*(0) for other paths;
both are configurable ([start_gate]). The heading must be within max_heading_error_rad of
theta*(0) once put on its nearest branch.

The ellipse is not a convergence boundary: in the noise-free model nearly every start
converges, and the real failure modes are reversing and wheel saturation (issue 12; the
ellipse admits (-0.7, 0, pi/2), which reverses on 8.6 % of its ticks on circle_r0.5_T9).
``kind = "region"`` gates on the start region ``qbotd basin`` measured instead
(qbotd.control.start_region): the start's grid point must converge within ``max_settle_s`` and
reverse and saturate on at most the configured fractions of its ticks; the heading is
part of the region, so ``max_heading_error_rad`` and the semi-axes do not apply. A region
measured for another table (by its fingerprint) refuses every start, naming
``start_gate.region``. The file is read when the config is checked, never in a tick.
"""

from __future__ import annotations

import math

from gains import GainTable
from qbotd.config import StartGateSection
from qbotd.control.start_region import Criterion, RegionError, cached_region, table_fingerprint

__all__ = [
    "NO_VALID_POSE", "gate_ellipse", "region_refusal", "start_mismatch", "start_refusal",
    "untracked_reason",
]  # fmt: skip

# how every refusal for want of a pose begins (after "refused: "): qbotd.runtime.autostart
# tries those again
NO_VALID_POSE = "no valid pose"
_NON_CIRCLE_RADIUS_M = 0.3
_UNTRACKED = "the robot is not tracked"


def untracked_reason(pose_source: object) -> str:
    """Why ``pose_source`` has no pose: its own explanation (a mocap source names its rigid
    body and what the stream contains) or a generic one."""
    explain = getattr(pose_source, "untracked_reason", None)
    return str(explain()) if callable(explain) else _UNTRACKED


def gate_ellipse(table: GainTable, gate: StartGateSection) -> tuple[float, float, float, float]:
    """(centre x, centre y, semi-axis x, semi-axis y) of the gate for this table."""
    ref = table.reference.params()
    if table.reference.kind == "circle":
        r = float(ref["radius_m"])
        cx, cy, ax, ay = 0.0, 0.0, 1.5 * r, r
    else:
        x0, _ = table.nominal_at(0.0)
        cx, cy, ax, ay = float(x0[0]), float(x0[1]), _NON_CIRCLE_RADIUS_M, _NON_CIRCLE_RADIUS_M
    if gate.semi_axis_x_m > 0.0 and gate.semi_axis_y_m > 0.0:
        cx, cy, ax, ay = gate.center_x_m, gate.center_y_m, gate.semi_axis_x_m, gate.semi_axis_y_m
    return cx, cy, ax, ay


def start_refusal(
    pose: tuple[float, float, float] | None,
    table: GainTable,
    gate: StartGateSection,
    *,
    untracked: str = _UNTRACKED,
) -> str | None:
    """Why a run may not start from ``pose`` (None: it may); ``untracked`` says why there is
    no pose (see ``untracked_reason``)."""
    if pose is None or not all(math.isfinite(v) for v in pose):
        return f"{NO_VALID_POSE}: {untracked}"
    if gate.kind == "none":
        return None
    if gate.kind == "region":
        return region_refusal(pose, table, gate)
    cx, cy, ax, ay = gate_ellipse(table, gate)
    x, y, theta = pose
    level = ((x - cx) / ax) ** 2 + ((y - cy) / ay) ** 2
    if level >= 1.0:
        return (
            f"start pose ({x:.3f}, {y:.3f}) m is outside the safe start region: ellipse at "
            f"({cx:.3f}, {cy:.3f}) with semi-axes {ax:.3f} x {ay:.3f} m (level {level:.2f} >= 1)"
        )
    theta0 = float(table.nominal_at(0.0)[0][2])
    heading_error = math.remainder(theta - theta0, 2.0 * math.pi)
    if abs(heading_error) >= gate.max_heading_error_rad:
        return (
            f"start heading {theta:.3f} rad is {heading_error:+.3f} rad from the reference's "
            f"{theta0:.3f} rad, beyond the {gate.max_heading_error_rad:.3f} rad allowed"
        )
    return None


def region_refusal(
    pose: tuple[float, float, float], table: GainTable, gate: StartGateSection
) -> str | None:
    """Why the measured start region ``gate.region`` refuses ``pose`` (None: it admits it)."""
    try:
        region = cached_region(gate.region_path())
    except RegionError as exc:  # pragma: no cover - the config check read it already
        return f"start_gate.region: {exc}"
    fingerprint = table_fingerprint(table)
    if fingerprint != region.table_fingerprint:
        return (
            f"start_gate.region: {region.path} was measured for the table {region.table} "
            f"({region.table_fingerprint}), not the loaded one ({fingerprint}); measure this "
            "table's with `qbotd basin`"
        )
    criterion = Criterion(
        max_settle_s=gate.max_settle_s,
        max_reversing_fraction=gate.max_reversing_fraction,
        max_saturated_fraction=gate.max_saturated_fraction,
    )
    try:
        return region.refusal(pose, criterion, nearest=gate.region_lookup == "nearest")
    except (ValueError, IndexError, KeyError) as exc:  # pragma: no cover - a broken file
        return f"start_gate.region: cannot judge the start from {region.path}: {exc}"


def start_mismatch(
    pose: tuple[float, float, float], expected: tuple[float, float, float], gate: StartGateSection
) -> str | None:
    """Why the measured pose is not the start the operator expected (None: it is)."""
    distance_m = math.hypot(pose[0] - expected[0], pose[1] - expected[1])
    heading_rad = abs(math.remainder(pose[2] - expected[2], 2.0 * math.pi))
    if distance_m > gate.x0_tolerance_m or heading_rad > gate.x0_tolerance_rad:
        return (
            f"measured start ({pose[0]:.3f}, {pose[1]:.3f}, {pose[2]:.3f}) is {distance_m:.3f} m "
            f"and {heading_rad:.3f} rad from the expected x0 ({expected[0]:.3f}, "
            f"{expected[1]:.3f}, {expected[2]:.3f}); tolerance {gate.x0_tolerance_m} m, "
            f"{gate.x0_tolerance_rad} rad"
        )
    return None
