"""Many starts stepped together: the daemon's tick against the in-process plant, as arrays.

``qbotd simulate`` runs one start through :class:`qbotd.runtime.daemon.Daemon` and
:class:`drivers.plant.DiffDrivePlant`; a basin sweep runs thousands. The starts share the
trajectory clock and the gains, so this module steps all of them at once: one numpy
operation per term of the law for every start, instead of one daemon per start. It is a
copy, term for term and in the same floating-point order, of

- the law (qbotd.control.controller.control): u = C u*(t) - K(t) (x - x*(t)), limited so that
  neither wheel exceeds ``max_wheel_speed_mps`` (v and omega scaled together);
- the run lifecycle of the daemon's tick as ``qbotd simulate`` drives it: the start at
  tick 0, trajectory time from the start command (a prompt plant) or from the first
  ``motion_threshold_m`` of wheel travel (with actuation latency or a start delay), the
  geofence and the motion timeout as faults, the last tick (at the horizon) commanding zero;
- the plant (drivers.plant): wheels clamped to 0.7 m/s, acting ``actuation_latency_s``
  after their command (split inside a step when the latency is not a whole number of
  steps), still until ``start_delay_s`` after the first non-zero command, the forward-speed
  and turn-rate scales, the exact unicycle step;
- the settle test of qbotd.runtime.summary (1 cm and 0.02 rad, to the end of the run).

K(t) and x*(t), u*(t) come from the table's own scalar functions (``gains_at``,
``nominal_floats_at``), once per distinct trajectory time in a tick, so they are the
floats the daemon uses. The law as it is on main: no pose filter, no latency prediction
(with no noise and no latency those are an identity). Pose noise and lost frames are
not modelled (a sweep is deterministic).

Per start: converged (finished and settled), settle time, and over the ticks the law drove
the base (starting or running; not the horizon's zero command) the fraction with v < 0
(reversing) and with the wheel limit acting (saturated).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drivers.plant import PlantParams
from gains import GainTable
from qbotd.control.controller import ControlParams
from qbotd.runtime.summary import HEADING_SETTLE_RAD, POSITION_SETTLE_M

__all__ = ["Outcomes", "SweepSetup", "run_starts"]

_STARTING, _RUNNING, _FINISHED, _FAULT = 0, 1, 2, 3
_STRAIGHT_RAD = 1e-9  # drivers.plant: below this turn per step, the straight-line formula
_WHOLE_STEP = 1e-9  # a latency this close to a whole number of steps is one


@dataclass(frozen=True)
class SweepSetup:
    """What every start of a sweep shares: the period, the law's parameters, the plant,
    and the daemon's run settings (``start_on``: "command" or "motion")."""

    dt_s: float
    control: ControlParams
    plant: PlantParams
    start_on: str
    motion_threshold_m: float
    motion_timeout_s: float
    run_duration_s: float
    geofence_m: tuple[float, float, float, float]


@dataclass(frozen=True)
class Outcomes:
    """Per start (arrays of one length): converged, settle time (NaN if not converged),
    reversing and saturated fractions of the driven ticks, faulted (geofence, motion
    timeout), driven ticks."""

    converged: np.ndarray
    settle_time_s: np.ndarray
    reversing_fraction: np.ndarray
    saturated_fraction: np.ndarray
    faulted: np.ndarray
    ticks: np.ndarray

    @staticmethod
    def concat(parts: list[Outcomes]) -> Outcomes:
        """The outcomes of consecutive chunks of starts, joined."""
        return Outcomes(
            *(np.concatenate([getattr(p, f) for p in parts]) for f in Outcomes.__dataclass_fields__)
        )


def _latency_steps(latency_s: float, dt_s: float) -> tuple[int, float]:
    """(whole steps m, fraction f): a command of tick k acts from (k + m + f) dt."""
    ratio = latency_s / dt_s
    whole = round(ratio)
    if abs(ratio - whole) < _WHOLE_STEP:
        return int(whole), 0.0
    return math.floor(ratio), ratio - math.floor(ratio)


class _Plant:
    """The plants of all starts: pose (heading as integrated), wheel travel, command history."""

    def __init__(self, starts: np.ndarray, params: PlantParams, dt_s: float) -> None:
        n = len(starts)
        self.x = starts[:, 0].copy()
        self.y = starts[:, 1].copy()
        self.th = starts[:, 2].copy()
        self.left = np.zeros(n)
        self.right = np.zeros(n)
        self.p = params
        self.dt_s = dt_s
        self.m, self.f = _latency_steps(params.actuation_latency_s, dt_s)
        self.hist = np.zeros((self.m + 2, 2, n))  # wheel commands of the last m + 2 ticks
        self.first_cmd = np.full(n, -1)  # tick of the first non-zero command

    def command(self, k: int, left: np.ndarray, right: np.ndarray) -> None:
        lim = self.p.max_wheel_speed_mps
        slot = self.hist[k % len(self.hist)]
        np.clip(left, -lim, lim, out=slot[0])
        np.clip(right, -lim, lim, out=slot[1])
        moved = (self.first_cmd < 0) & ((slot[0] != 0.0) | (slot[1] != 0.0))
        self.first_cmd[moved] = k

    def _wheels(self, k: int) -> np.ndarray:
        return self.hist[k % len(self.hist)] if k >= 0 else np.zeros_like(self.hist[0])

    def step(self, k: int) -> None:
        """Advance from tick k to k + 1."""
        dt = self.dt_s
        t0 = k * dt
        if self.f == 0.0:
            segments = [(self._wheels(k - self.m), t0, dt)]
        else:
            cut = self.f * dt
            segments = [
                (self._wheels(k - self.m - 1), t0, cut),
                (self._wheels(k - self.m), t0 + cut, dt - cut),
            ]
        moving_from = np.where(
            self.first_cmd >= 0, self.first_cmd * dt + self.p.start_delay_s, np.inf
        )
        for wheels, a, length in segments:
            # moving for the whole segment, for part of it (the start delay ends), or not
            late = np.clip(a + length - moving_from, 0.0, length)
            span = np.where(moving_from <= a, length, late)
            self._advance(wheels[0], wheels[1], span)

    def _advance(self, lw: np.ndarray, rw: np.ndarray, dt: np.ndarray) -> None:
        p = self.p
        v = p.forward_speed_scale * 0.5 * (lw + rw)
        w = p.omega_scale * (rw - lw) / p.wheel_base_m
        self.left += (v - 0.5 * w * p.wheel_base_m) * dt
        self.right += (v + 0.5 * w * p.wheel_base_m) * dt
        dth = w * dt
        straight = np.abs(dth) < _STRAIGHT_RAD
        heading = self.th + 0.5 * dth
        th_next = self.th + dth
        with np.errstate(divide="ignore", invalid="ignore"):
            radius = np.where(straight, 0.0, v / np.where(straight, 1.0, w))
        self.x += np.where(
            straight, v * dt * np.cos(heading), radius * (np.sin(th_next) - np.sin(self.th))
        )
        self.y -= np.where(
            straight, -(v * dt * np.sin(heading)), radius * (np.cos(th_next) - np.cos(self.th))
        )
        self.th = th_next


def _law_at(table: GainTable, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """K (6, n) and (x*, y*, theta*, v*, omega*) (5, n) at each start's time, from the
    table's scalar functions once per distinct time."""
    if t[0] == t.min() == t.max():
        times, inverse = t[:1], np.zeros(len(t), dtype=np.intp)
    else:
        times, inverse = np.unique(t, return_inverse=True)
    k = np.empty((len(times), 6))
    nom = np.empty((len(times), 5))
    for i, ti in enumerate(times.tolist()):
        k[i] = table.gains_at(ti)
        x_nom, u_nom = table.nominal_floats_at(ti)
        nom[i] = (*x_nom, *u_nom)
    return k[inverse].T, nom[inverse].T


def run_starts(table: GainTable, starts: np.ndarray, setup: SweepSetup) -> Outcomes:
    """Run every start (rows of X, Y, THETA) through a whole trajectory; their outcomes."""
    starts = np.asarray(starts, dtype=np.float64).reshape(-1, 3)
    n = len(starts)
    dt = setup.dt_s
    c = setup.control
    plant = _Plant(starts, setup.plant, dt)
    # the pose source puts the heading on the branch nearest theta*(0) (PlantPoseSource)
    theta0 = float(table.nominal_at(0.0)[0][2])
    offset = 2.0 * np.pi * np.round((theta0 - starts[:, 2]) / (2.0 * np.pi))
    mode = np.full(n, _STARTING, dtype=np.int8)
    k0 = np.zeros(n)
    settle_t = np.full(n, np.nan)
    prev_good = np.zeros(n, dtype=bool)
    driven = np.zeros(n, dtype=np.int64)
    reversing = np.zeros(n, dtype=np.int64)
    saturated = np.zeros(n, dtype=np.int64)
    gx0, gx1, gy0, gy1 = setup.geofence_m
    half_base = 0.5 * c.wheel_base_m
    limit = int((table.duration + setup.motion_timeout_s + 1.0) / dt) + 2
    start_s = 0.0  # the start is applied before tick 0 (as qbotd simulate does)
    for k in range(limit):
        act = mode <= _RUNNING
        if not act.any():
            break
        now = k * dt
        x, y = plant.x, plant.y
        thm = plant.th + offset
        out = act & ~((gx0 <= x) & (x <= gx1) & (gy0 <= y) & (y <= gy1))
        mode[out] = _FAULT
        act &= ~out
        starting = act & (mode == _STARTING)
        if starting.any():
            if setup.start_on == "command":
                begin = starting
            else:
                travel = 0.5 * (np.abs(plant.left) + np.abs(plant.right))
                begin = starting & (travel >= setup.motion_threshold_m)
                late = starting & ~begin & (now - start_s > setup.motion_timeout_s)
                mode[late] = _FAULT
                act &= ~late
            mode[begin] = _RUNNING
            k0[begin] = k
        running = act & (mode == _RUNNING)
        t = np.where(running, now - k0 * dt, 0.0)
        finishing = running & (t >= setup.run_duration_s)
        t[finishing] = setup.run_duration_s
        tc = np.minimum(np.maximum(t, 0.0), table.duration)
        if act.any() and not act.all():
            tc[~act] = tc[act][0]  # the ended starts' law is not used: one time fewer
        gains, nom = _law_at(table, tc)
        ex, ey, eth = x - nom[0], y - nom[1], thm - nom[2]
        v = c.v_correction * nom[3] - (gains[0] * ex + gains[1] * ey + gains[2] * eth)
        w = c.omega_correction * nom[4] - (gains[3] * ex + gains[4] * ey + gains[5] * eth)
        bad = ~(np.isfinite(v) & np.isfinite(w))
        v[bad] = 0.0
        w[bad] = 0.0
        fastest = np.abs(v) + half_base * np.abs(w)
        sat = fastest > c.max_wheel_speed_mps
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.where(sat, c.max_wheel_speed_mps / fastest, 1.0)
        v = np.where(sat, v * scale, v)
        w = np.where(sat, w * scale, w)
        # the run log's sample (qbotd.runtime.summary.settle_index): a good streak to the end
        good = (np.hypot(ex, ey) < POSITION_SETTLE_M) & (np.abs(eth) < HEADING_SETTLE_RAD)
        settle_t = np.where(act & good & ~prev_good, t, settle_t)
        prev_good = np.where(act, good, prev_good)
        drive = act & ~finishing
        driven += drive
        reversing += drive & (v < 0.0)
        saturated += drive & sat
        mode[finishing] = _FINISHED
        half = 0.5 * w * setup.plant.wheel_base_m
        zero = ~drive
        left, right = v - half, v + half
        left[zero] = 0.0
        right[zero] = 0.0
        plant.command(k, left, right)
        plant.step(k)
    converged = (mode == _FINISHED) & prev_good
    with np.errstate(divide="ignore", invalid="ignore"):
        denominator = np.maximum(driven, 1)
        return Outcomes(
            converged=converged,
            settle_time_s=np.where(converged, settle_t, np.nan),
            reversing_fraction=reversing / denominator,
            saturated_fraction=saturated / denominator,
            faulted=mode == _FAULT,
            ticks=driven,
        )
