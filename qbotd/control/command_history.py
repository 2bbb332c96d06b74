"""The commands already sent, as a motion model: where the unicycle they drive goes.

Each command is stored with the time it takes effect on the robot (its send time plus
the believed actuation latency) and the model's pose at that moment, accumulated one
exact arc at a time in a frame of its own. The motion between any two moments covered
by the ring is then two lookups and one composition (``move``; a caller that keeps
its anchor, as the filter does, needs one lookup), whatever the horizon:
no per-tick integration over the history, no numpy, no allocation beyond the floats.

Before the oldest stored command the model stands still; after the newest it keeps the
newest command (the one in effect until the next one lands). The ring is preallocated;
the loop thread is its only user (one owner, no lock).
"""

from __future__ import annotations

import math

__all__ = ["CommandHistory", "arc"]


def arc(
    x: float, y: float, th: float, v_mps: float, omega_radps: float, *, dt_s: float
) -> tuple[float, float, float]:
    """The unicycle moved exactly for ``dt_s`` at constant (v, omega) (negative dt: back)."""
    half = 0.5 * omega_radps * dt_s
    if abs(half) > 1e-4:
        chord = v_mps * dt_s * math.sin(half) / half
    else:
        chord = v_mps * dt_s * (1.0 - half * half / 6.0)
    heading = th + half
    return x + chord * math.cos(heading), y + chord * math.sin(heading), th + 2.0 * half


class CommandHistory:
    """A ring of ``capacity`` commands: effect time, believed body velocity, model pose.

    capacity: how many ticks back the model reaches (size it to the oldest pose the
    controller may use plus the actuation latency, at the loop's rate).
    """

    def __init__(self, capacity: int) -> None:
        if capacity < 2:
            raise ValueError(f"capacity must be >= 2, got {capacity}")
        self._cap = capacity
        self._eff = [0.0] * capacity  # effect time, s (monotonic)
        self._v = [0.0] * capacity
        self._w = [0.0] * capacity
        self._x = [0.0] * capacity  # model pose at the effect time
        self._y = [0.0] * capacity
        self._th = [0.0] * capacity
        # Entries are numbered as appended; number s lives at s % capacity. The last lookup's
        # entry is the next one's start: the loop's lookups move a step or two per tick.
        self._total = 0
        self._n = 0
        self._hint = 0

    def __len__(self) -> int:
        return self._n

    def clear(self) -> None:
        """Forget every command (the model stands still until the next one)."""
        self._n = 0

    def append(self, effect_s: float, v_mps: float, omega_radps: float) -> None:
        """A command sent now that acts on the robot from ``effect_s`` on."""
        cap, total = self._cap, self._total
        i = total % cap
        if self._n == 0:
            self._x[i] = self._y[i] = self._th[i] = 0.0
        else:
            last = (total - 1) % cap
            if effect_s < self._eff[last]:  # a latency that shrank: never backwards
                effect_s = self._eff[last]
            self._x[i], self._y[i], self._th[i] = arc(
                self._x[last], self._y[last], self._th[last],
                self._v[last], self._w[last], dt_s=effect_s - self._eff[last],
            )  # fmt: skip
        self._eff[i], self._v[i], self._w[i] = effect_s, v_mps, omega_radps
        self._total = total + 1
        if self._n < cap:
            self._n += 1

    def at(self, t_s: float) -> tuple[float, float, float]:
        """The model's pose at ``t_s`` in its own frame (for ``move``)."""
        n, cap, eff = self._n, self._cap, self._eff
        if n == 0:
            return 0.0, 0.0, 0.0
        newest = self._total - 1
        if t_s >= eff[newest % cap]:
            s = newest
        else:
            oldest = newest - n + 1
            s = self._hint
            if s < oldest:  # (comparisons: cheaper than min and max on the loop thread)
                s = oldest
            elif s > newest:
                s = newest
            while s > oldest and eff[s % cap] > t_s:
                s -= 1
            while s < newest and eff[(s + 1) % cap] <= t_s:
                s += 1
            self._hint = s
            if eff[s % cap] > t_s:  # before the oldest command: standing still there
                i = s % cap
                return self._x[i], self._y[i], self._th[i]
        i = s % cap
        return arc(self._x[i], self._y[i], self._th[i], self._v[i], self._w[i], dt_s=t_s - eff[i])

    def move(
        self, x: float, y: float, th: float, from_s: float, to_s: float
    ) -> tuple[float, float, float]:
        """The world pose (x, y, th) at ``from_s`` carried to ``to_s`` by the model's motion."""
        if from_s == to_s or self._n == 0:
            return x, y, th
        ax, ay, ath = self.at(from_s)
        bx, by, bth = self.at(to_s)
        c, s = math.cos(ath), math.sin(ath)
        dx, dy = bx - ax, by - ay
        fwd, left = c * dx + s * dy, -s * dx + c * dy
        c, s = math.cos(th), math.sin(th)
        return x + c * fwd - s * left, y + s * fwd + c * left, th + (bth - ath)
