"""Timing of one duty cycle: phase bounds and the prescribed swing and rope-length profiles.

The swing and the drag profiles are known from the case before the run; the hoist profile
starts at the end of digging and the drag profile of the return at the end of the (slack)
dump, each from the rope's chord length and rate at that instant, so they are built during
the integration (:func:`hoist_profile`, :func:`drag_return_profile`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from .profiles import Profile, trapezoid_knots

if TYPE_CHECKING:  # the model imports this module
    from .equations import Model

__all__ = ["Schedule", "build_schedule", "drag_return_profile", "hoist_profile"]


@dataclass
class Schedule:
    """Prescribed motions and phase boundaries of one cycle (possibly time-scaled)."""

    bounds: list[tuple[str, float, float]]
    swing: Profile
    drag: Profile
    hoist: Profile | None
    scale: float
    drag_return: Profile | None = None  # drag profile after the slack dump (built at its start)
    t_return: float = math.inf

    def phase_at(self, t: float) -> str:
        for name, a, b in self.bounds:
            if t < b:
                return name
        return self.bounds[-1][0]


def build_schedule(model: Model, scale: float = 1.0) -> Schedule:
    """Phase bounds and the swing/drag profiles (the hoist profile is fixed at the end of digging)."""
    cyc, m = model.cyc, model.m
    T1 = cyc["dig_s"]
    T2 = T1 + cyc["hoist_swing_s"]
    T3 = T2 + cyc["dump_s"]
    T4 = T3 + cyc["return_s"]
    bounds = [("dig", 0.0, T1), ("hoist_swing", T1, T2), ("dump", T2, T3), ("return", T3, T4)]
    dq = math.radians(cyc["swing_angle_deg"])
    ta, td = cyc["swing_accel_s"], cyc["swing_delay_s"]
    vc = dq / (T2 - T1 - td - ta)
    vr = -dq / (T4 - T3 - ta)
    swing = Profile(
        [0.0, T1 + td, T1 + td + ta, T2 - ta, T2, T3, T3 + ta, T4 - ta, T4],
        [0.0, 0.0, vc, vc, 0.0, 0.0, vr, vr, 0.0],
        0.0,
    )
    vd, ramp = cyc["drag_speed_dig_m_s"], cyc["ramp_s"]
    tk, vk = [0.0, T1], [-vd, -vd]
    a, b = trapezoid_knots(T1, T2, -vd, cyc["drag_out_hoist_m"], ramp)
    tk += a
    vk += b
    a, b = trapezoid_knots(T2, T3, 0.0, cyc["drag_out_dump_m"], ramp)
    tk += a
    vk += b
    drag = Profile(tk, vk, m.q0[1])  # dig, hoist_swing, then the (slack) pay-out while dumping
    sc = Schedule(
        bounds=[(n, a_ * scale, b_ * scale) for n, a_, b_ in bounds],
        swing=swing.scaled(scale),
        drag=drag.scaled(scale),
        hoist=None,
        scale=scale,
        t_return=T3 * scale,
    )
    return sc


def drag_return_profile(model: Model, T3: float, ld3: float, v3: float, scale: float) -> Profile:
    """Drag taut again after dumping: from its chord (length, rate) back to the initial length."""
    cyc = model.cyc
    T4 = T3 + cyc["return_s"]
    a, b = trapezoid_knots(T3, T4, v3, model.m.q0[1] - ld3, cyc["ramp_s"])
    return Profile([T3] + a, [v3] + b, ld3).scaled(scale)


def hoist_profile(model: Model, T1: float, lh1: float, v1: float, lh0: float, scale: float) -> Profile:
    cyc = model.cyc
    T2 = T1 + cyc["hoist_swing_s"]
    T3 = T2 + cyc["dump_s"]
    T4 = T3 + cyc["return_s"]
    ramp = cyc["ramp_s"]
    tk, vk = [T1], [v1]
    a, b = trapezoid_knots(T1, T2, v1, -cyc["hoist_in_m"], ramp)
    tk += a
    vk += b
    a, b = trapezoid_knots(T2, T3, 0.0, 0.0, ramp)
    tk += a
    vk += b
    pr = Profile(tk, vk, lh1)
    a, b = trapezoid_knots(T3, T4, 0.0, lh0 - cyc["return_clearance_m"] - pr(T3)[0], ramp)
    return pr.extend(a, b).scaled(scale)
