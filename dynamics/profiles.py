"""Prescribed motions: piecewise-linear velocity profiles (continuous speed, stepwise acceleration).

A rope length or the swing angle follows ``x(t) = x0 + int v``, with ``v`` linear between knots,
so velocities are continuous (no impulsive rope snatch) and accelerations jump only at knots,
where the integrator is restarted.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass

import numpy as np

__all__ = ["Profile", "trapezoid_knots"]


@dataclass
class Profile:
    t: np.ndarray  # knot times (s), strictly increasing
    v: np.ndarray  # velocity at the knots
    x0: float  # position at t[0]

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, float)
        self.v = np.asarray(self.v, float)
        dt = np.diff(self.t)
        self.a = np.diff(self.v) / np.where(dt > 0, dt, 1.0)
        self.x = self.x0 + np.concatenate([[0.0], np.cumsum(0.5 * (self.v[1:] + self.v[:-1]) * dt)])
        # plain lists: scalar look-ups in the right-hand side are faster than numpy indexing
        self._t, self._v, self._a, self._x = (list(map(float, a)) for a in (self.t, self.v, self.a, self.x))

    def __call__(self, t: float) -> tuple[float, float, float]:
        """(position, velocity, acceleration) at ``t``; constant velocity outside the knots."""
        T, V = self._t, self._v
        if t <= T[0]:
            return self.x0 + V[0] * (t - T[0]), V[0], 0.0
        if t >= T[-1]:
            return self._x[-1] + V[-1] * (t - T[-1]), V[-1], 0.0
        k = bisect_right(T, t) - 1
        tau = t - T[k]
        a = self._a[k]
        return self._x[k] + V[k] * tau + 0.5 * a * tau * tau, V[k] + a * tau, a

    def extend(self, t_knots, v_knots) -> Profile:
        """A copy with extra knots appended (times after the last one)."""
        return Profile(np.concatenate([self.t, t_knots]), np.concatenate([self.v, v_knots]), self.x0)

    def scaled(self, k: float) -> Profile:
        """The same path run ``k`` times slower (t -> k t, v -> v / k)."""
        return Profile(self.t * k, self.v / k, self.x0)


def trapezoid_knots(
    t0: float, t1: float, v0: float, delta: float, ramp: float, v_end: float = 0.0
) -> tuple[list[float], list[float]]:
    """Knots after ``t0`` of a move by ``delta`` over [t0, t1]: v0 -> cruise (ramp), cruise, -> v_end (ramp).

    The cruise speed solves ``delta = v0 r/2 + vc (T - r) + v_end r/2``.
    """
    T = t1 - t0
    vc = (delta - 0.5 * ramp * (v0 + v_end)) / (T - ramp)
    return [t0 + ramp, t1 - ramp, t1], [vc, vc, v_end]
