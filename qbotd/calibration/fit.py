"""The least-squares calibration of a recorded run: speed scales and latencies.

Model (the robot as the controller sees it): a command (v, omega) sent at a tick is held
until the next tick and moves the robot ``actuation_latency_s`` later at
``speed_scale * v`` forward and ``omega_scale * omega`` turning. From every measured
pose (each at its own stamp: the tick's stamp minus the pose's age) a window of
``window_s`` runs to a later pose. Over a window [a, b]:

    forward travel  d = ((p_b - p_a) . h_mid) / sinc(dtheta / 2)   (the arc from its chord)
    heading change  dtheta = theta_b - theta_a
    d      = speed_scale * integral of v over [a - L, b - L]
    dtheta = omega_scale * integral of omega over [a - L, b - L]

The integrals of the held commands are exact (piecewise linear cumulative sums), so no
pose is differentiated: a pose's noise enters two windows (as the start of one, the end
of another), with opposite signs, so the sigmas below (which count the windows as
independent) are on the safe side. Windows from every pose rather than end to end: on
the 27 s circle with 1 mm and 0.5 degree of noise the latency's spread over seeds fell
from about 15 ms to 3 ms. The window is longer than any latency searched plus a pose's
age: a command reacts to the noise of the pose it was computed from, and a window's
shifted command span holds the tick of its first pose exactly when the latency is below
the window, so a window shorter than the latency tried makes the residual step there
(0.2 s windows put a 0.2 s latency at 0.19 s); with 0.6 s windows the error over seeds
is 1 to 2 ms at latencies of 0 to 0.3 s, within the reported sigma. For every latency L on
a 1 ms grid both scales are fitted by least squares (through the origin); the latency
is the one with the least residual, both channels weighted by their residual variance,
refined by a parabola through its neighbours. Sigmas: the scales' from the residual
variance (sigma^2 / sum x^2), the latency's from the curvature of chi^2 (chi^2 rises by
1 at one sigma). Before the first recorded tick the command was zero (a recording starts
with the run's start; the daemon commands zero while idle).

Pose latency is how old each pose was when its tick used it (``pose_age_s``, measured
from the pose's own stamp: the NatNet frame's camera exposure, latency fields included).
It is reported as the mean over the run with its spread (standard deviation), and needs
no fit: the daemon's prediction reads it per tick; it is the figure to watch when the
mocap network or Motive's settings change. The fitted actuation latency is measured
against the same pose stamps, so an error in them moves it by as much.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from qbotd.calibration.recorded import CalibrationError, RecordedRun

__all__ = ["Calibration", "FitLimits", "calibrate_run"]


@dataclass(frozen=True)
class FitLimits:
    """window_s: the windows' length (keep it above max_latency_s plus the pose age);
    max_latency_s: the latency searched up to;
    min_duration_s, min_travel_m, min_turn_rad: what a run must hold to be calibrated."""

    window_s: float = 0.6
    max_latency_s: float = 0.5
    min_duration_s: float = 3.0
    min_travel_m: float = 0.5
    min_turn_rad: float = 1.0


@dataclass(frozen=True)
class Calibration:
    """The estimates with their one-sigma uncertainties (the JSON keys), and what they
    came from: windows used, running time, the pose series read, residual RMS."""

    speed_scale: float
    speed_scale_sigma: float
    omega_scale: float
    omega_scale_sigma: float
    actuation_latency_s: float
    actuation_latency_s_sigma: float
    pose_latency_s: float
    pose_latency_s_sigma: float
    windows: int
    duration_s: float
    pose_series: str
    residual_travel_m: float
    residual_turn_rad: float

    def to_dict(self) -> dict[str, float | int | str]:
        """Plain JSON-ready values."""
        return asdict(self)


def _cumulative(stamp_s: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The integral of the held command from the first tick up to each tick."""
    held = np.nan_to_num(u[:-1]) * np.diff(stamp_s)
    return np.concatenate(([0.0], np.cumsum(held)))


def _integral(stamp_s: np.ndarray, cum: np.ndarray, last: float, t: np.ndarray) -> np.ndarray:
    """The cumulative integral at times ``t`` (zero before the first tick, the last
    command held after the last)."""
    out: np.ndarray = np.interp(t, stamp_s, cum, left=0.0, right=cum[-1])
    after = t > stamp_s[-1]
    out[after] += last * (t[after] - stamp_s[-1])
    return out


def _windows(run: RecordedRun, window_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Window ends (pose stamps), forward travel and heading change per window."""
    tau = run.pose_stamp_s
    good = np.isfinite(run.pose).all(axis=1) & np.isfinite(tau) & run.running
    tau, pose = tau[good], run.pose[good]
    if len(tau) < 3:
        raise CalibrationError("the run holds too few measured poses to calibrate")
    order = np.argsort(tau, kind="stable")
    tau, pose = tau[order], pose[order]
    fresh = np.concatenate(([True], np.diff(tau) > 1e-6))  # one pose used by several ticks
    tau, pose = tau[fresh], pose[fresh]
    b = np.searchsorted(tau, tau + window_s)  # one window from every pose
    a = np.flatnonzero(b < len(tau))
    b = b[a]
    dtheta = pose[b, 2] - pose[a, 2]
    mid = 0.5 * (pose[a, 2] + pose[b, 2])
    chord = (pose[b, 0] - pose[a, 0]) * np.cos(mid) + (pose[b, 1] - pose[a, 1]) * np.sin(mid)
    travel = chord / np.sinc(dtheta / (2.0 * math.pi))  # numpy's sinc is sin(pi x)/(pi x)
    return np.column_stack((tau[a], tau[b])), travel, dtheta


def _fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Scale through the origin, residual sum of squares, sum of x^2."""
    sxx = float(x @ x)
    scale = float(x @ y) / sxx if sxx > 0.0 else math.nan
    r = y - scale * x
    return scale, float(r @ r), sxx


def calibrate_run(run: RecordedRun, limits: FitLimits | None = None) -> Calibration:
    """Fit the scales and the actuation latency of ``run``; raises CalibrationError when
    it is too short or moved too little to tell."""
    lim = limits or FitLimits()
    stamps = run.stamp_s
    duration_s = float(stamps[run.running][-1] - stamps[run.running][0])
    if duration_s < lim.min_duration_s:
        raise CalibrationError(
            f"the run lasted {duration_s:.2f} s; at least {lim.min_duration_s:g} s are needed"
        )
    ends, travel, turn = _windows(run, lim.window_s)
    cum_v, cum_w = _cumulative(stamps, run.u_v_mps), _cumulative(stamps, run.u_omega_radps)
    last_v, last_w = (
        float(np.nan_to_num(run.u_v_mps[-1])),
        float(np.nan_to_num(run.u_omega_radps[-1])),
    )
    if float(np.abs(travel).sum()) < lim.min_travel_m:
        raise CalibrationError(
            f"the robot moved {float(np.abs(travel).sum()):.2f} m; at least "
            f"{lim.min_travel_m:g} m of travel are needed to calibrate the speed"
        )
    if float(np.abs(turn).sum()) < lim.min_turn_rad:
        raise CalibrationError(
            f"the robot turned {float(np.abs(turn).sum()):.2f} rad; at least "
            f"{lim.min_turn_rad:g} rad of turning are needed to calibrate the turn rate"
        )
    lags = np.arange(0.0, lim.max_latency_s + 5e-4, 1e-3)
    rss = np.empty((len(lags), 2))
    for i, lag in enumerate(lags):
        t = ends - lag
        xv = _integral(stamps, cum_v, last_v, t[:, 1]) - _integral(stamps, cum_v, last_v, t[:, 0])
        xw = _integral(stamps, cum_w, last_w, t[:, 1]) - _integral(stamps, cum_w, last_w, t[:, 0])
        rss[i] = _fit(xv, travel)[1], _fit(xw, turn)[1]
    n = len(travel)
    var = np.maximum(rss.min(axis=0) / max(n - 2, 1), 1e-18)
    chi2 = rss[:, 0] / var[0] + rss[:, 1] / var[1]
    k = int(np.argmin(chi2))
    lag, lag_sigma = _refine(lags, chi2, k)
    t = ends - lag
    xv = _integral(stamps, cum_v, last_v, t[:, 1]) - _integral(stamps, cum_v, last_v, t[:, 0])
    xw = _integral(stamps, cum_w, last_w, t[:, 1]) - _integral(stamps, cum_w, last_w, t[:, 0])
    sv, rss_v, sxx_v = _fit(xv, travel)
    sw, rss_w, sxx_w = _fit(xw, turn)
    ages = run.pose_age_s[run.running & np.isfinite(run.pose_age_s)]
    if not (math.isfinite(lag_sigma) and math.isfinite(sv) and math.isfinite(sw)):
        raise CalibrationError(
            "the commands hardly changed over the run: the latency cannot be told from it "
            "(calibrate on a run with a start or a transient, e.g. from the thesis's start)"
        )
    return Calibration(
        speed_scale=sv,
        speed_scale_sigma=math.sqrt(rss_v / max(n - 1, 1) / sxx_v),
        omega_scale=sw,
        omega_scale_sigma=math.sqrt(rss_w / max(n - 1, 1) / sxx_w),
        actuation_latency_s=lag,
        actuation_latency_s_sigma=lag_sigma,
        pose_latency_s=float(ages.mean()) if len(ages) else math.nan,
        pose_latency_s_sigma=float(ages.std()) if len(ages) else math.nan,
        windows=n,
        duration_s=duration_s,
        pose_series=run.source,
        residual_travel_m=math.sqrt(rss_v / n),
        residual_turn_rad=math.sqrt(rss_w / n),
    )


def _refine(lags: np.ndarray, chi2: np.ndarray, k: int) -> tuple[float, float]:
    """The minimum of a parabola fitted to chi^2 around grid point ``k`` (5 ms each side,
    fewer at the grid's ends) and the sigma its curvature gives."""
    lo, hi = max(0, k - 5), min(len(lags), k + 6)
    if hi - lo < 3:
        return float(lags[k]), math.nan
    c2, c1, _ = np.polyfit(lags[lo:hi] - lags[k], chi2[lo:hi], 2)
    if c2 <= 0.0:
        return float(lags[k]), math.nan
    shift = float(np.clip(-c1 / (2.0 * c2), lags[lo] - lags[k], lags[hi - 1] - lags[k]))
    return max(0.0, float(lags[k]) + shift), 1.0 / math.sqrt(c2)
