"""Per contact pair: the FE contact force and line load, the FE peak pressure, and the Hertz
estimate from the FE load - line contact of parallel wires, point contact of crossed ones
(Johnson, *Contact Mechanics*, 1985, ch. 4) - withheld and flagged beyond first yield."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ropefem.reference.hertz import crossed_cylinders, line_contact

from .contact import ContactOperator, ContactRows
from .results import ContactPair, Flag
from .stations import end_distance, strand_coordinate

__all__ = ["pair_results"]

# first yield of an elliptical Hertz contact at p0 ~ 1.60 Y for nu = 0.3 (Johnson 1985, ch. 6,
# axisymmetric case; elliptical contacts are close to it)
_POINT_CONTACT_YIELD_P0 = 1.60


def pair_results(
    op: ContactOperator, u: np.ndarray, info: dict[str, Any], band_m: float, yield_Pa: float, h_bin: float
) -> tuple[list[ContactPair], list[Flag]]:
    """One :class:`ContactPair` per pair of ``op`` at the displacement ``u``; ``band_m``: end zone
    left out of the line load; ``h_bin``: bin length (m) along the strand for the line load."""
    p = op.pressure(u)
    wires = {w_["name"]: w_ for w_ in info.get("wires", [])}
    out, flags = [], []
    for k, rows in enumerate(op.pairs):
        sel = op.row_pair == k
        rec, fl = _one_pair(rows, p[sel], op.w[sel], int(sel.sum()), info, wires, band_m, yield_Pa, h_bin)
        out.append(rec)
        flags += fl
    return out, flags


def _one_pair(
    rows: ContactRows,
    pk: np.ndarray,
    wk: np.ndarray,
    candidates: int,
    info: dict[str, Any],
    wires: dict[str, dict[str, Any]],
    band_m: float,
    yield_Pa: float,
    h_bin: float,
) -> tuple[ContactPair, list[Flag]]:
    xk = rows.x
    force = float(np.sum(pk * wk))
    rec = ContactPair(
        pair=[int(rows.pair[0]), int(rows.pair[1])],
        names=list(rows.names),
        contact_force_N=force,
        penalty_Pa_per_m=rows.penalty_Pa_per_m,
        candidate_points=candidates,
        active_points=int(np.sum(pk > 0)),
        max_initial_overlap_adjusted_m=rows.max_adjusted_overlap_m,
        line_load_N_per_m=0.0,
        line_load_max_N_per_m=0.0,
        peak_pressure_Pa=0.0,
        hertz_peak_pressure_Pa=0.0,
        hertz_half_width_m=0.0,
        hertz_max_von_mises_Pa=0.0,
    )
    if force <= 0:
        return rec, []
    # facet-averaged pressure (the raw Gauss-point peak is noisy)
    _, inv = np.unique(rows.slave_facet, return_inverse=True)
    pf = np.bincount(inv, weights=pk * wk) / np.bincount(inv, weights=wk)
    rec.line_load_N_per_m, rec.line_load_max_N_per_m = _line_load(pk, wk, xk, info, band_m, h_bin)
    rec.peak_pressure_Pa = float(pf.max())
    s_slave, s_master = rows.surfaces
    R1 = s_slave.radius_m
    R2 = s_master.radius_m if s_master is not None else None
    a_, b_ = wires.get(rows.names[0], {}), wires.get(rows.names[1], {})
    crossing = bool(a_.get("direction") and b_.get("direction") and a_["direction"] != b_["direction"])
    rec.contact_type = "crossing" if crossing else "line"
    rec.hertz_peak_pressure_Pa = rec.hertz_half_width_m = rec.hertz_max_von_mises_Pa = None
    if crossing and R1 and R2:
        theta = float(a_.get("lay_angle_rad", 0.0) + b_.get("lay_angle_rad", 0.0))
        return rec, _crossing_hertz(rec, rows, (R1, R2), pk, wk, h_bin, theta, yield_Pa)
    if rec.line_load_N_per_m and R1 and R2:
        return rec, _line_hertz(rec, rows, (R1, R2), yield_Pa)
    return rec, []


def _line_load(
    pk: np.ndarray, wk: np.ndarray, xk: np.ndarray, info: dict[str, Any], band_m: float, h_bin: float
) -> tuple[float | None, float | None]:
    """Mean and peak force per length (N/m) of the contact line, binned along the strand away from
    the ends; (None, None) when the contact is too short to define one (a point-like patch)."""
    s = strand_coordinate(xk, info)
    mid = (end_distance(xk, info) >= band_m) & (pk > 0)
    if not mid.any():
        return None, None
    nb = max(1, int(math.ceil((s[mid].max() - s[mid].min()) / h_bin)))
    edges = np.linspace(s[mid].min(), s[mid].max() + 1e-12, nb + 1)
    ib = np.clip(np.searchsorted(edges, s[mid], side="right") - 1, 0, nb - 1)
    Fb = np.bincount(ib, weights=(pk * wk)[mid], minlength=nb)
    cen = np.stack([np.bincount(ib, weights=(pk * wk)[mid] * xk[mid, c], minlength=nb) for c in range(3)], 1)
    ok = Fb > 0
    cen[ok] = cen[ok] / Fb[ok, None]
    c_ok = cen[ok]
    if c_ok.shape[0] < 2:
        return None, None
    seg = np.linalg.norm(np.diff(c_ok, axis=0), axis=1)
    L = float(seg.sum()) * c_ok.shape[0] / (c_ok.shape[0] - 1)
    lb = np.empty(c_ok.shape[0])
    lb[1:-1] = 0.5 * (seg[1:] + seg[:-1])
    lb[0], lb[-1] = seg[0], seg[-1]
    return float(Fb.sum()) / L, float(np.max(Fb[ok] / lb))


def _crossing_hertz(
    rec: ContactPair,
    rows: ContactRows,
    radii: tuple[float, float],
    pk: np.ndarray,
    wk: np.ndarray,
    h_bin: float,
    theta: float,
    yield_Pa: float,
) -> list[Flag]:
    """Cross-laid wires touch in separate patches: Hertz point contact of crossed cylinders under
    the largest patch force; their axes cross at beta_1 + beta_2 (``theta``)."""
    s_slave, s_master = rows.surfaces
    assert s_master is not None
    on = pk > 0
    xa, fa = rows.x[on], (pk * wk)[on]
    pp = cKDTree(xa).query_pairs(h_bin, output_type="ndarray")
    n = xa.shape[0]
    g = coo_matrix((np.ones(len(pp)), (pp[:, 0], pp[:, 1])), shape=(n, n)) if len(pp) else coo_matrix((n, n))
    ncomp, lab = connected_components(g, directed=False)
    Fp = np.bincount(lab, weights=fa, minlength=ncomp)
    rec.line_load_N_per_m = rec.line_load_max_N_per_m = None
    rec.patches, rec.max_patch_force_N, rec.crossing_angle_rad = int(ncomp), float(Fp.max()), theta
    if theta <= 1e-3:
        return []
    pc = crossed_cylinders(
        float(Fp.max()),
        *radii,
        theta,
        s_slave.E_Pa,
        s_slave.nu,
        s_master.E_Pa,
        s_master.nu,
    )
    rec.hertz_peak_pressure_Pa, rec.hertz_semi_axes_m = pc.peak_pressure_Pa, list(pc.semi_axes_m)
    if pc.peak_pressure_Pa <= _POINT_CONTACT_YIELD_P0 * yield_Pa:
        return []
    rec.hertz_peak_pressure_Pa = None
    return [
        plasticity_flag(
            rows.names,
            "hertz_peak_pressure_Pa",
            "crossing-wire Hertz pressure beyond first yield (p0 > 1.60 Y)",
            yield_Pa,
        )
    ]


def _line_hertz(rec: ContactPair, rows: ContactRows, radii: tuple[float, float], yield_Pa: float) -> list[Flag]:
    """Hertz line contact of two parallel cylinders under the FE mean line load."""
    s_slave, s_master = rows.surfaces
    assert rec.line_load_N_per_m is not None and s_master is not None
    hz = line_contact(
        rec.line_load_N_per_m,
        *radii,
        s_slave.E_Pa,
        s_slave.nu,
        s_master.E_Pa,
        s_master.nu,
    )
    rec.hertz_peak_pressure_Pa = hz.peak_pressure_Pa
    rec.hertz_half_width_m = hz.half_width_m
    rec.hertz_max_von_mises_Pa = hz.max_von_mises_Pa
    rec.hertz_max_von_mises_depth_m = hz.depth_max_von_mises_m
    if hz.max_von_mises_Pa <= yield_Pa:
        return []
    rec.hertz_max_von_mises_Pa = None
    return [
        plasticity_flag(
            rows.names, "hertz_max_von_mises_Pa", "Hertz subsurface von Mises above the yield strength", yield_Pa
        )
    ]


def plasticity_flag(names: Any, quantity: str, what: str, yield_Pa: float) -> Flag:
    """A flag for a contact result withheld because linear elasticity does not hold there."""
    return Flag(
        where=f"contact {names[0]}/{names[1]}",
        quantity=quantity,
        reason=f"{what}: local plasticity, linear elasticity not valid there",
        yield_strength_Pa=yield_Pa,
    )
