"""Strand centreline with a rotation-minimising frame, and the wire centrelines wound around it.

Lengths in metres, angles in radians.  ``s`` is the arc length of the strand centreline,
``0`` at end 0 (fixed end) and ``length_m`` at end 1 (loaded end).

* straight: the centreline is the ``z`` axis, frame ``n = x``, ``b = y``, ``t = z``.
* sheave: tangent + circular arc of radius ``D / 2`` (wrap angle ``theta``) + tangent, in the
  ``x-z`` plane; the sheave axis is ``y`` through the origin and the arc's apex is at
  ``(0, 0, D / 2)``.  For a plane curve the plane's normal is parallel-transported, so
  ``b = y`` and ``n = b x t`` is a rotation-minimising (zero-twist) frame, exactly.

Wire centreline: ``p(s) = c(s) + r (cos(phi) n(s) + sin(phi) b(s))`` with
``phi = phase + sign 2 pi s / lay``; ``(n, b, t)`` is right-handed, so ``sign = +1`` (Z) is a
right-hand helix.  On the bend this keeps the lay measured along the strand centreline.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize

from .construction import Construction, Wire

__all__ = [
    "Centreline",
    "wire_points",
    "wire_tangents",
    "wire_arc_length",
    "sampled_layer_clearances",
    "sampled_interlayer_clearances",
]


@dataclass(frozen=True)
class Centreline:
    """Strand axis: straight (``wrap_angle_rad = 0``) or tangent + arc + tangent."""

    kind: str
    length_m: float  # total centreline length
    pitch_radius_m: float = math.inf
    wrap_angle_rad: float = 0.0
    tangent_length_m: float = 0.0

    @classmethod
    def from_placement(cls, pl: dict[str, Any]) -> Centreline:
        if pl["kind"] == "straight":
            return cls("straight", pl["length_m"])
        Rp = pl["sheave_pitch_diameter_m"] / 2
        th, T = pl["wrap_angle_rad"], pl["tangent_length_m"]
        return cls("sheave", 2 * T + Rp * th, Rp, th, T)

    @property
    def arc_start_m(self) -> float:
        return self.tangent_length_m

    @property
    def arc_end_m(self) -> float:
        return self.tangent_length_m + (self.pitch_radius_m * self.wrap_angle_rad if self.kind == "sheave" else 0.0)

    def frame(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Centre points ``c`` and unit vectors ``t, n, b`` at arc lengths ``s``, each ``(len(s), 3)``."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        m = len(s)
        if self.kind == "straight":
            c = np.zeros((m, 3))
            c[:, 2] = s
            t = np.tile([0.0, 0.0, 1.0], (m, 1))
            n = np.tile([1.0, 0.0, 0.0], (m, 1))
            b = np.tile([0.0, 1.0, 0.0], (m, 1))
            return c, t, n, b
        Rp, th, T = self.pitch_radius_m, self.wrap_angle_rad, self.tangent_length_m
        # angle psi from the apex (+z), clockwise seen from +y: point Rp (sin psi, 0, cos psi)
        psi = np.clip((s - T) / Rp - th / 2, -th / 2, th / 2)
        c = Rp * np.stack([np.sin(psi), np.zeros(m), np.cos(psi)], axis=1)
        t = np.stack([np.cos(psi), np.zeros(m), -np.sin(psi)], axis=1)
        before = s < T
        after = s > T + Rp * th
        c[before] += (s[before] - T)[:, None] * t[before]
        c[after] += (s[after] - T - Rp * th)[:, None] * t[after]
        b = np.tile([0.0, 1.0, 0.0], (m, 1))
        n = np.cross(b, t)
        return c, t, n, b

    def end(self, which: int) -> dict[str, list[float]]:
        """End-face centre and the unit strand-axis direction pointing out of the strand."""
        s = 0.0 if which == 0 else self.length_m
        c, t, _, _ = self.frame(np.array([s]))
        axis = -t[0] if which == 0 else t[0]
        return {"point_m": [float(v) for v in c[0]], "axis": [float(v) for v in axis]}

    def curvature(self, s: np.ndarray) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        if self.kind == "straight":
            return np.zeros_like(s)
        on_arc = (s >= self.arc_start_m) & (s <= self.arc_end_m)
        return np.where(on_arc, 1.0 / self.pitch_radius_m, 0.0)


def _phase(w: Wire, s: np.ndarray) -> np.ndarray:
    if w.lay_length_m is None:
        return np.zeros_like(s)
    return w.phase_rad + w.sign * 2 * math.pi * s / w.lay_length_m


def wire_points(cl: Centreline, w: Wire, s: np.ndarray) -> np.ndarray:
    """Points (m) of the wire centreline at strand arc lengths ``s``, shape ``(len(s), 3)``."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    c, _, n, b = cl.frame(s)
    phi = _phase(w, s)
    return c + w.helix_radius_m * (np.cos(phi)[:, None] * n + np.sin(phi)[:, None] * b)


def wire_tangents(cl: Centreline, w: Wire, s: np.ndarray) -> np.ndarray:
    """Derivative ``dp/ds`` of the wire centreline (not normalised), shape ``(len(s), 3)``.

    Frame derivatives on the arc: ``n = b x t`` points to the sheave centre, so ``t' = kappa n``,
    ``n' = -kappa t`` and ``b' = 0`` (Frenet-Serret with zero torsion).
    """
    s = np.atleast_1d(np.asarray(s, dtype=float))
    c, t, n, b = cl.frame(s)
    k = cl.curvature(s)
    phi = _phase(w, s)
    dphi = 0.0 if w.lay_length_m is None else w.sign * 2 * math.pi / w.lay_length_m
    r = w.helix_radius_m
    return (1.0 - r * k * np.cos(phi))[:, None] * t + r * dphi * (-np.sin(phi)[:, None] * n + np.cos(phi)[:, None] * b)


def wire_arc_length(cl: Centreline, w: Wire, n: int = 20001) -> float:
    """Arc length (m) of the wire centreline between the two end planes (Simpson's rule)."""
    s = np.linspace(0.0, cl.length_m, n if n % 2 else n + 1)
    speed = np.linalg.norm(wire_tangents(cl, w, s), axis=1)
    h = s[1] - s[0]
    return float(h / 3 * (speed[0] + speed[-1] + 4 * speed[1:-1:2].sum() + 2 * speed[2:-1:2].sum()))


def sampled_layer_clearances(cons: Construction, cl: Centreline, n_s: int | None = None) -> list[dict[str, float]]:
    """Smallest surface gap between neighbouring wires of each layer, from the actual geometry.

    For each neighbour pair (i, i+1) of a layer, the distance between ``p_i(s)`` and
    ``p_{i+1}(s + ds)`` is sampled on a grid of ``s`` along the strand and ``ds`` in a window of
    1.5 wire spacings; each row's minimum over ``ds`` is refined by nested grids, the local
    minima of these along ``s`` are the candidates, and the best few are refined in (s, ds)
    by a local minimisation.
    On a bend the gap shrinks on the inside of the bend (by micrometres), so this is the number
    to trust; for a straight strand it reproduces :func:`geometry.construction.layer_clearance`.
    Returns per layer ``{"layer", "clearance_m", "s_m"}``.
    """
    out = []
    Ltot = cl.length_m
    for L in cons.layers:
        if L.n_wires < 2:
            continue
        wires = [w for w in cons.wires if w.layer == L.number]
        span = 1.5 * L.lay_length_m / L.n_wires
        ns = n_s or int(min(4000, max(400, 40 * Ltot / (L.lay_length_m / L.n_wires))))
        s = np.linspace(0.0, Ltot, ns)
        ds = np.linspace(-span, span, 61)
        cands = []  # (interpolated distance, pair index, s, s + ds)
        for i, w in enumerate(wires):
            v = wires[(i + 1) % len(wires)]
            pw = wire_points(cl, w, s)
            S2 = np.clip(s[:, None] + ds[None, :], 0.0, Ltot)
            pv = wire_points(cl, v, S2.ravel()).reshape(ns, len(ds), 3)
            d = np.linalg.norm(pv - pw[:, None, :], axis=2)
            j = d.argmin(axis=1)
            # refine each row's minimum over ds with nested grids (the bend changes gaps by um)
            centre, width = S2[np.arange(ns), j], ds[1] - ds[0]
            for _ in range(6):
                g = np.clip(centre[:, None] + width * np.linspace(-1.0, 1.0, 11)[None, :], 0.0, Ltot)
                dg = np.linalg.norm(wire_points(cl, v, g.ravel()).reshape(ns, 11, 3) - pw[:, None, :], axis=2)
                k = dg.argmin(axis=1)
                centre, width = g[np.arange(ns), k], width / 5
            row = dg[np.arange(ns), k]
            # local minima along s (including the ends)
            is_min = np.r_[row[0] <= row[1], (row[1:-1] <= row[:-2]) & (row[1:-1] <= row[2:]), row[-1] <= row[-2]]
            for k in np.flatnonzero(is_min):
                cands.append((float(row[k]), i, float(s[k]), float(centre[k])))
        cands.sort(key=lambda c: c[0])
        best_d, best_s = math.inf, 0.0
        for d0, i, s0, s1 in cands[:6]:
            w, v = wires[i], wires[(i + 1) % len(wires)]

            def dist(x: np.ndarray, w=w, v=v) -> float:
                a = np.clip(x, 0.0, Ltot)
                return float(np.linalg.norm(wire_points(cl, w, a[:1]) - wire_points(cl, v, a[1:])))

            res = minimize(
                dist,
                np.array([s0, s1]),
                method="Nelder-Mead",
                options={"xatol": 1e-10, "fatol": 1e-13, "maxiter": 4000},
            )
            if res.fun < best_d:
                best_d, best_s = float(res.fun), float(np.clip(res.x[0], 0, Ltot))
        out.append({"layer": L.number, "clearance_m": best_d - L.wire_diameter_m, "s_m": best_s})
    return out


def sampled_interlayer_clearances(cons: Construction, cl: Centreline) -> list[dict[str, float]]:
    """Smallest surface gap between a layer's wires and those of the layer below (core = layer 0).

    Straight strands: exactly the layer's ``radial_gap_m`` (the tube around a helix spans
    ``r +- R`` radially).  Over a sheave the helices are wound around a curved axis, so it is
    sampled: KD-tree nearest neighbours on centreline points, refined by a local minimisation.
    Returns per layer ``{"layer", "clearance_m", "s_m"}``.
    """
    from scipy.spatial import cKDTree

    out = []
    for L in cons.layers:
        below = [w for w in cons.wires if w.layer == L.number - 1]
        here = [w for w in cons.wires if w.layer == L.number]
        R_below = below[0].radius_m
        ds = min(L.wire_radius_m, R_below) / 4
        s = np.linspace(0.0, cl.length_m, int(math.ceil(cl.length_m / ds)) + 1)
        Pb = np.vstack([wire_points(cl, w, s) for w in below])
        tree = cKDTree(Pb)
        best = []
        for w in here:
            d, j = tree.query(wire_points(cl, w, s))
            i = int(np.argmin(d))
            best.append((float(d[i]), w, below[j[i] // len(s)], float(s[i]), float(s[j[i] % len(s)])))
        best.sort(key=lambda b: b[0])
        dmin, s_at = math.inf, 0.0
        for d0, w, v, s0, s1 in best[:8]:

            def dist(x: np.ndarray, w=w, v=v) -> float:
                a = np.clip(x, 0.0, cl.length_m)
                return float(np.linalg.norm(wire_points(cl, w, a[:1]) - wire_points(cl, v, a[1:])))

            res = minimize(
                dist,
                np.array([s0, s1]),
                method="Nelder-Mead",
                options={"xatol": 1e-11, "fatol": 1e-14, "maxiter": 4000},
            )
            d = min(res.fun, d0)
            if d < dmin:
                dmin, s_at = d, float(np.clip(res.x[0], 0, cl.length_m))
        out.append({"layer": L.number, "clearance_m": dmin - L.wire_radius_m - R_below, "s_m": s_at})
    return out
