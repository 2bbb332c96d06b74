"""What ``qbotd calibrate`` prints and writes: a table for people, a TOML fragment for
``--config`` (``[run] v_correction = 1 / speed_scale``, ``omega_correction = 1 /
omega_scale``, ``[control] actuation_latency_s``), checked against the config's own
limits so that every ``--config`` accepts it as it is."""

from __future__ import annotations

from qbotd.calibration.fit import Calibration
from qbotd.calibration.recorded import CalibrationError
from qbotd.config import ConfigError, parse_config

__all__ = ["fragment", "table"]

_ROWS = (
    ("speed_scale", "", "forward speed driven / commanded"),
    ("omega_scale", "", "turn rate driven / commanded"),
    ("actuation_latency_s", "s", "command sent to the robot moving on it"),
    ("pose_latency_s", "s", "pose age at its tick (mean, spread as sigma)"),
)


def table(cal: Calibration, source: str) -> str:
    """The estimates as an aligned table, then what they imply for the config."""
    values = cal.to_dict()
    lines = [f"calibration of {source} ({cal.windows} windows over {cal.duration_s:.1f} s, "
             f"pose series {cal.pose_series!r})", ""]  # fmt: skip
    for key, unit, what in _ROWS:
        value, sigma = float(values[key]), float(values[f"{key}_sigma"])
        lines.append(f"  {key:<20} {value:>9.4f} +- {sigma:<7.4f} {unit:<2} {what}")
    lines += [
        "",
        f"  residual RMS: {1000 * cal.residual_travel_m:.2f} mm of travel, "
        f"{cal.residual_turn_rad:.4f} rad of turn per window",
        f"  config: [run] v_correction = {1 / cal.speed_scale:.4f}, omega_correction = "
        f"{1 / cal.omega_scale:.4f}; [control] actuation_latency_s = "
        f"{cal.actuation_latency_s:.4f}",
    ]
    return "\n".join(lines)


def fragment(cal: Calibration, source: str, table: str | None = None) -> str:
    """The TOML fragment; raises CalibrationError when a value is beyond what the config
    can hold (a correction outside (0, 2], a latency over 1 s). table: write the
    corrections as a ``[[corrections]]`` entry for that table instead of ``[run]``."""
    v_corr, w_corr = 1.0 / cal.speed_scale, 1.0 / cal.omega_scale
    if table is None:
        where = "[run]"
    else:
        where = (
            "[[corrections]]\n# The corrections of this table alone ([run]'s hold for the "
            f"others).\ntable = {_toml_string(table)}"
        )
    text = f"""\
# Written by qbotd calibrate from {source}
# ({cal.windows} windows over {cal.duration_s:.1f} s; one sigma after each value):
#   speed_scale {cal.speed_scale:.4f} +- {cal.speed_scale_sigma:.4f}, omega_scale \
{cal.omega_scale:.4f} +- {cal.omega_scale_sigma:.4f},
#   actuation latency {cal.actuation_latency_s:.4f} +- {cal.actuation_latency_s_sigma:.4f} s, \
pose latency {cal.pose_latency_s:.4f} +- {cal.pose_latency_s_sigma:.4f} s.
# Use it as --config, or copy the keys into the robot's config (deploy/CALIBRATION.md).

{where}
# 1 / speed_scale: multiplies the nominal forward speed (the thesis's robot needed 0.83).
v_correction = {v_corr:.6g}
# 1 / omega_scale: multiplies the nominal turn rate.
omega_correction = {w_corr:.6g}

[control]
# From a command's tick to the robot moving on it, s (the prediction uses it).
actuation_latency_s = {cal.actuation_latency_s:.6g}
"""
    import tomllib

    try:
        parse_config(tomllib.loads(text))
    except ConfigError as exc:
        raise CalibrationError(f"the calibration cannot be written as a config: {exc}") from None
    return text


def _toml_string(text: str) -> str:
    """A TOML basic string (JSON's escapes are TOML's for these)."""
    import json

    return json.dumps(text, ensure_ascii=False)
