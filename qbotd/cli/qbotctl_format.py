"""How qbotctl shows one robot's status and one state sample as text."""

from __future__ import annotations

from typing import Any

from qbotd.telemetry import StateSample

__all__ = ["format_sample", "format_status"]


def format_status(status: dict[str, Any]) -> str:
    lines = [f"robot {status.get('robot')}: mode {status.get('mode')}"]
    age = status.get("pose_age")
    lines.append(f"  pose age: {'none' if age is None else f'{age * 1e3:.1f} ms'}")
    lines.append(f"  table: {status.get('table') or 'none'}")
    for group in ("loop", "drivers", "telemetry"):
        values = status.get(group) or {}
        if isinstance(values, dict) and values:
            shown = ", ".join(f"{k}={v}" for k, v in values.items())
            lines.append(f"  {group}: {shown}")
    neighbours = status.get("neighbours") or {}
    if isinstance(neighbours, dict) and neighbours:
        heard = ", ".join(_neighbour(k, v) for k, v in neighbours.items() if isinstance(v, dict))
        lines.append(f"  neighbours: {heard}")
    return "\n".join(lines)


def _neighbour(robot_id: str, n: dict[str, Any]) -> str:
    """``qbot2 at (0.450, 0.050) m, 12 ms ago`` (``, forgotten`` once past the timeout)."""
    try:
        where = f"{robot_id} at ({float(n['x_m']):.3f}, {float(n['y_m']):.3f}) m, "
        text = where + f"{float(n['age_s']) * 1e3:.0f} ms ago"
    except (KeyError, TypeError, ValueError):
        return f"{robot_id} (malformed)"
    return text if n.get("fresh", True) else text + ", forgotten"


def format_sample(s: StateSample) -> str:
    x, y, th = s.pose
    ex, ey, eth = s.error
    return (f"t={s.t_s:7.2f}s  pose=({x:+.3f}, {y:+.3f}, {th:+.3f})  "
            f"err=({ex:+.4f}, {ey:+.4f}, {eth:+.4f})  "
            f"u=({s.u[0]:+.3f}, {s.u[1]:+.3f})  {s.mode}")  # fmt: skip
