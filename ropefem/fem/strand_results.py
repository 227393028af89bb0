"""Per-wire results of a solved strand and its mid-strand strain and twist rates.

Peak von Mises and principal stress per wire are taken away from the end zones (the clamp and
the loaded plate disturb the field there); a peak above the yield strength is withheld and
flagged because linear elasticity does not hold there. The axial force is the section force at
mid-strand (straight: the plane normal to the axis; on a sheave: the plane normal to the strand
tangent at mid-wrap).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .post import Quadrature, axial_force, principal, quadrature, stresses, vertex_displacement, von_mises
from .results import Flag, WireResult
from .stations import end_distance, is_straight, mid_station, strand_coordinate, strand_length

__all__ = ["StressField", "stress_field", "end_band", "wire_results", "mid_strand_rates"]


@dataclass
class StressField:
    """Stress at the quadrature points: sigma (ne, nq, 3, 3), von Mises and the largest principal
    stress (ne, nq), Pa; the strand coordinate and the end distance of each point (m)."""

    q: Quadrature
    sigma: np.ndarray
    von_mises: np.ndarray
    max_principal: np.ndarray
    s: np.ndarray
    end_distance: np.ndarray


def stress_field(basis: Any, u: np.ndarray, E_elem: np.ndarray, nu_elem: np.ndarray, info: dict) -> StressField:
    sig = stresses(basis, u, E_elem, nu_elem, 2)
    q = quadrature(basis, 2)
    x = q.x.reshape(-1, 3)
    return StressField(
        q=q,
        sigma=sig,
        von_mises=von_mises(sig),
        max_principal=principal(sig)[..., 0],
        s=strand_coordinate(x, info).reshape(q.dV.shape),
        end_distance=end_distance(x, info).reshape(q.dV.shape),
    )


def end_band(info: dict[str, Any]) -> float:
    """Width (m) of the end zones left out of the peak stresses: two strand diameters, at most a
    quarter of the length (a tenth of it when the diameter is unknown)."""
    strand_d = float(info.get("strand_diameter_m") or 0.0)
    L = strand_length(info)
    return min(2.0 * strand_d, 0.25 * L) if strand_d else 0.1 * L


def _wire_axial_force(field: StressField, emask: np.ndarray, info: dict[str, Any], h: float) -> float:
    q, sig, L, s_mid = field.q, field.sigma, strand_length(info), mid_station(info)
    e0 = info["ends"]["end0"]
    if is_straight(info):
        axis = -np.asarray(e0["axis"], float)
        return axial_force(q, sig, axis, np.asarray(e0["point_m"], float), s_mid, max(h, 0.05 * L), emask)
    # section at mid-wrap, normal = strand tangent there (least-squares slope of x over s)
    xm = q.x[emask].reshape(-1, 3)
    sm = field.s[emask].ravel()
    near = np.abs(sm - s_mid) < 2 * h
    c = xm[near].mean(axis=0)
    tdir = np.linalg.lstsq(np.c_[sm[near] - s_mid, np.ones(near.sum())], xm[near] - c, rcond=None)[0][0]
    tdir /= np.linalg.norm(tdir)
    return axial_force(q, sig, tdir, c, 0.0, max(h, 0.02 * L), emask)


def wire_results(
    field: StressField,
    bodies: list[dict[str, Any]],
    body_elem: np.ndarray,
    info: dict[str, Any],
    h: float,
    band: float,
    yield_Pa: float,
) -> tuple[list[WireResult], list[Flag]]:
    """One :class:`WireResult` per body (the sheave's without an axial force) and the flags."""
    vm, s1, q = field.von_mises, field.max_principal, field.q
    wires, flags = [], []
    for b in bodies:
        emask = body_elem == b["id"]
        F = _wire_axial_force(field, emask, info, h) if b["kind"] == "wire" else None
        keep = emask[:, None] & (field.end_distance >= band)
        if not keep.any():
            keep = emask[:, None] & np.ones_like(field.end_distance, dtype=bool)
        vals = np.where(keep, vm, -np.inf)
        e, k = np.unravel_index(int(np.argmax(vals)), vals.shape)
        vmax, loc = float(vm[e, k]), q.x[e, k]
        allmax = float(np.max(np.where(emask[:, None], vm, -np.inf)))
        p_vals = np.where(keep, s1, -np.inf)
        ep, kp = np.unravel_index(int(np.argmax(p_vals)), p_vals.shape)
        rec = WireResult(
            id=b["id"],
            name=b["name"],
            layer=b["layer"],
            axial_force_N=F,
            max_von_mises_Pa=vmax,
            location_m=loc.tolist(),
            max_principal_Pa=float(s1[ep, kp]),
            max_principal_location_m=q.x[ep, kp].tolist(),
            fe_volume_m3=float(q.dV[emask].sum()),
        )
        if vmax > yield_Pa:
            flags.append(
                Flag(
                    where=b["name"],
                    quantity="max_von_mises_Pa, max_principal_Pa",
                    reason="von Mises above the yield strength: linear elasticity not valid",
                    yield_strength_Pa=yield_Pa,
                    location_m=loc.tolist(),
                )
            )
            rec.max_von_mises_Pa = rec.max_principal_Pa = None
        elif allmax > yield_Pa:
            flags.append(
                Flag(
                    where=f"{b['name']} end zone (within {band:.3g} m of an end)",
                    quantity="max_von_mises_Pa",
                    reason="von Mises above the yield strength at the clamped/loaded end (boundary-condition "
                    "artefact); linear elasticity not valid there",
                    yield_strength_Pa=yield_Pa,
                )
            )
        wires.append(rec)
    return wires, flags


def mid_strand_rates(
    skm: Any, basis: Any, u: np.ndarray, bodies: list[dict[str, Any]], body_elem: np.ndarray, info: dict[str, Any]
) -> dict[str, float | None]:
    """Straight strands: the axial strain between L/4 and 3L/4 from the core's mean axial
    displacement (free of end effects), and the twist rates there from the mean rotation
    (e_theta . u)/r about the strand axis of the first helical layer's vertices (the strand's
    unwinding, Costello's tau_s) and of the core's outer vertices (with frictionless contact the
    core may turn differently: normal contact forces through its axis put no torque on it).
    Empty when the stations hold no vertices."""
    L = strand_length(info)
    e0 = info["ends"]["end0"]
    axis, origin = -np.asarray(e0["axis"], float), np.asarray(e0["point_m"], float)
    uv = vertex_displacement(basis, u)
    vid = np.unique(skm.t[:, np.nonzero(body_elem == 0)[0]])
    s_v = (skm.p[:, vid].T - origin) @ axis
    ua = uv[vid] @ axis
    lo, hi = np.abs(s_v - 0.25 * L) < 0.05 * L, np.abs(s_v - 0.75 * L) < 0.05 * L
    if not (lo.any() and hi.any()):
        return {}

    def twist(vids: np.ndarray, min_frac: float) -> float | None:
        X = skm.p[:, vids].T - origin
        sv = X @ axis
        rvec = X - np.outer(sv, axis)
        r = np.linalg.norm(rvec, axis=1)
        ok = r > min_frac * r.max()
        et = np.cross(axis, rvec) / np.where(r > 0, r, 1.0)[:, None]
        phi = np.einsum("ij,ij->i", et, uv[vids]) / np.where(r > 0, r, 1.0)
        a_, b_ = ok & (np.abs(sv - 0.25 * L) < 0.05 * L), ok & (np.abs(sv - 0.75 * L) < 0.05 * L)
        if a_.any() and b_.any():
            return float((phi[b_].mean() - phi[a_].mean()) / (sv[b_].mean() - sv[a_].mean()))
        return None

    out: dict[str, float | None] = {
        "axial_strain_mid": float((ua[hi].mean() - ua[lo].mean()) / (s_v[hi].mean() - s_v[lo].mean()))
    }
    layer1 = [b["id"] for b in bodies if b["layer"] == 1]
    if layer1:
        out["twist_mid_rad_per_m"] = twist(np.unique(skm.t[:, np.isin(body_elem, layer1)]), 0.0)
    out["core_twist_mid_rad_per_m"] = twist(vid, 0.5)
    return out
