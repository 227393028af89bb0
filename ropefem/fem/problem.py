"""The FE driver: a strand case + its mesh -> contact solution -> results.json / solution.vtu.

``solve_case(case, mesh, axial_force_N=None, progress=True) -> FieldSolution``

Steps: bodies from the mesh groups (core first, layer by layer, sheave last) and vertices shared
between bodies duplicated (bodies are separate solids that only interact through contact);
P2 (or P1) vector basis; stiffness (``assembly.elasticity_matrix``); contact pairs found from
the geometry (``contact.find_pairs``) and their Gauss-point-to-surface gap operators; supports
and end plate (``bcs``); active-set Newton (``newton``); post-processing (``post``) with the
Hertz estimate from the FE line load (``ropefem.reference.hertz``) and validity flags.
"""

from __future__ import annotations

import json
import math
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from ropefem.io import write_json
from ropefem.progress import status
from ropefem.schema import CaseError

__all__ = ["solve_case", "FieldSolution", "NewtonError", "separate_bodies", "body_layout"]

_WIRE = re.compile(r"^wire_(\d+)_(\d+)$")


class NewtonError(RuntimeError):
    """The contact iteration did not converge (active set or residual); carries the history."""

    def __init__(self, message: str, history: list[dict]):
        self.history = history
        tail = "; ".join(
            f"it {h['iteration']}: active {h['active']} changed {h['changed']} res {h['residual']:.2e}"
            for h in history[-4:]
        )
        super().__init__(f"{message} | {tail}")


def body_layout(mesh) -> tuple[np.ndarray, list[dict[str, Any]]]:
    """Body id per element and the body list [{id, name, layer, index, kind}] from the
    subdomain names ``wire_<layer>_<index>`` and ``sheave`` (id order: core, layers, sheave)."""
    bodies = []
    for name in mesh.subdomains:
        m = _WIRE.match(name)
        if m:
            bodies.append({"name": name, "layer": int(m.group(1)), "index": int(m.group(2)), "kind": "wire"})
        elif name == "sheave":
            bodies.append({"name": name, "layer": -1, "index": 0, "kind": "sheave"})
    bodies.sort(key=lambda b: (b["kind"] == "sheave", b["layer"], b["index"]))
    body = np.full(mesh.t.shape[1], -1, dtype=np.int64)
    for k, b in enumerate(bodies):
        b["id"] = k
        body[mesh.subdomains[b["name"]]] = k
    if np.any(body < 0):
        raise CaseError(
            "mesh",
            f"{int(np.sum(body < 0))} elements",
            "every element in a wire_* or sheave group",
            "elements outside the bodies",
        )
    return body, bodies


def separate_bodies(mesh, body_elem: np.ndarray):
    """Duplicate vertices shared by elements of different bodies (gmsh merges coincident points,
    e.g. where two wires touch at a vertex), remapping subdomains and boundaries."""
    from skfem import MeshTet

    nv = mesh.p.shape[1]
    key = body_elem[None, :] * nv + mesh.t
    uk, inv = np.unique(key.ravel(), return_inverse=True)
    if uk.size == nv and np.all(uk % nv == np.arange(nv)):
        return mesh, 0
    newt = inv.reshape(mesh.t.shape)
    m2 = MeshTet(np.ascontiguousarray(mesh.p[:, uk % nv]), newt, sort_t=False)
    N = np.int64(uk.size)

    def fkey(tri):
        s = np.sort(tri, axis=0).astype(np.int64)
        return (s[0] * N + s[1]) * N + s[2]

    allk = fkey(m2.facets)
    order = np.argsort(allk)
    bnd = {}
    for name, fac in (mesh.boundaries or {}).items():
        fac = np.asarray(fac, dtype=np.int64)
        owner = body_elem[mesh.f2t[0, fac]]
        tri = np.searchsorted(uk, owner[None, :] * nv + mesh.facets[:, fac])
        k = fkey(tri)
        pos = np.searchsorted(allk[order], k)
        bnd[name] = np.sort(order[np.clip(pos, 0, order.size - 1)])
    m2 = m2.with_boundaries(bnd).with_subdomains({k: np.asarray(v) for k, v in mesh.subdomains.items()})
    return m2, int(uk.size - nv)


def _sig(x: Any, digits: int = 7) -> Any:
    """Round floats to ``digits`` significant digits (stable, byte-identical JSON)."""
    if isinstance(x, dict):
        return {k: _sig(v, digits) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_sig(v, digits) for v in x]
    if isinstance(x, (np.floating, float)):
        v = float(x)
        if not math.isfinite(v):
            return None
        return float(f"{v:.{digits}g}")
    if isinstance(x, np.integer):
        return int(x)
    return x


@dataclass
class FieldSolution:
    """Results (results.json content), timings and the fields for the VTU output."""

    results: dict[str, Any]
    timings: dict[str, float]
    basis: Any = field(repr=False, default=None)
    u: np.ndarray | None = field(repr=False, default=None)
    body_elem: np.ndarray | None = field(repr=False, default=None)
    E_elem: np.ndarray | None = field(repr=False, default=None)
    nu_elem: np.ndarray | None = field(repr=False, default=None)
    layer_elem: np.ndarray | None = field(repr=False, default=None)
    contact: Any = field(repr=False, default=None)
    sigma: np.ndarray | None = field(repr=False, default=None)

    def write(self, out_dir: str | Path, vtu: bool = True) -> None:
        """solution.vtu (volume), contact.vtu (slave contact facets: pressure, gap),
        results.json (deterministic), timings.json."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        if vtu and self.basis is not None:
            from .vtu import solution_vtu, write_vtu

            assert self.u is not None and self.body_elem is not None and self.layer_elem is not None

            solution_vtu(
                out / "solution.vtu",
                self.basis,
                self.u,
                self.body_elem,
                self.E_elem,
                self.nu_elem,
                cell_data={"wire_id": self.body_elem.astype(np.int32), "layer_id": self.layer_elem.astype(np.int32)},
                sigma=self.sigma,
            )
            op = self.contact
            if op is not None and op.nrows:
                mesh = self.basis.mesh
                p = op.pressure(self.u)
                g = op.gap(self.u)
                fac = np.concatenate([r.slave_facet for r in op.pairs])
                uf, inv = np.unique(fac, return_inverse=True)
                wsum = np.bincount(inv, weights=op.w)
                pf = np.bincount(inv, weights=op.w * p) / wsum
                gf = np.bincount(inv, weights=op.w * g) / wsum
                pair = np.bincount(inv, weights=op.row_pair.astype(float)) / np.bincount(inv)
                verts = mesh.facets[:, uf]
                uv, vinv = np.unique(verts.ravel(), return_inverse=True)
                write_vtu(
                    out / "contact.vtu",
                    mesh.p[:, uv].T,
                    vinv.reshape(3, -1).T,
                    cell_data={"contact_pressure": pf, "gap": gf, "pair": np.rint(pair).astype(np.int32)},
                    cell_type="triangle",
                )
        write_json(out / "results.json", self.results)
        write_json(out / "timings.json", self.timings)


# --------------------------------------------------------------------------- helpers


def _material(case: dict, bodies: list[dict], body_elem: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    mat = case["material"]
    kinds = np.array([b["kind"] == "sheave" for b in bodies])
    sheave = kinds[body_elem]
    E = np.where(sheave, mat["sheave_youngs_modulus_Pa"], mat["youngs_modulus_Pa"]).astype(float)
    nu = np.where(sheave, mat["sheave_poisson_ratio"], mat["poisson_ratio"]).astype(float)
    rho = np.full(body_elem.size, mat["density_kg_m3"], dtype=float)
    return E, nu, rho


def _strand_coordinate(x: np.ndarray, info: dict) -> np.ndarray:
    """A monotone coordinate (m) along the strand: the axis for straight strands; for a sheave the
    arc length at the pitch radius of the angle about the sheave axis (from end0's side)."""
    pl = info.get("placement", {})
    e0 = info["ends"]["end0"]
    if pl.get("kind") == "sheave" and pl.get("sheave_center_m") is not None:
        c = np.asarray(pl["sheave_center_m"], float)
        ax = np.asarray(pl["sheave_axis"], float)
        ax /= np.linalg.norm(ax)
        r0 = np.asarray(e0["point_m"], float) - c
        r0 -= (r0 @ ax) * ax
        r0 /= np.linalg.norm(r0)
        r1 = np.cross(ax, r0)
        v = x - c
        ang = np.arctan2(v @ r1, v @ r0)
        t1 = np.asarray(info["ends"]["end1"]["point_m"], float) - c
        if float(np.arctan2(t1 @ r1, t1 @ r0)) < 0:
            ang = -ang
        ang = np.mod(ang + 0.5 * np.pi, 2 * np.pi) - 0.5 * np.pi
        return ang * float(pl.get("pitch_radius_m") or np.linalg.norm(info["ends"]["end0"]["point_m"]))
    a = -np.asarray(e0["axis"], float)
    return (x - np.asarray(e0["point_m"], float)) @ a


def _end_distance(x: np.ndarray, info: dict) -> np.ndarray:
    """Distance (m) of points from the nearer end plane (inward)."""
    d = []
    for e in ("end0", "end1"):
        p = np.asarray(info["ends"][e]["point_m"], float)
        a = np.asarray(info["ends"][e]["axis"], float)
        d.append((p - x) @ a)
    return np.minimum(*d)


def _strand_length(info: dict) -> float:
    pl = info.get("placement", {})
    if pl.get("kind") == "sheave":
        R = float(pl.get("pitch_radius_m") or 0.5 * pl["sheave_pitch_diameter_m"])
        return 2 * float(pl["tangent_length_m"]) + float(pl["wrap_angle_rad"]) * R
    p0 = np.asarray(info["ends"]["end0"]["point_m"], float)
    p1 = np.asarray(info["ends"]["end1"]["point_m"], float)
    return float(np.linalg.norm(p1 - p0))


def _pair_results(op, u: np.ndarray, info: dict, band_m: float, mat: dict, h_bin: float) -> tuple[list, list]:
    from ropefem.reference.hertz import line_contact

    p = op.pressure(u)
    out, flags = [], []
    for k, rows in enumerate(op.pairs):
        sel = op.row_pair == k
        pk, wk, xk = p[sel], op.w[sel], rows.x
        force = float(np.sum(pk * wk))
        s_slave, s_master = rows.surfaces
        rec: dict[str, Any] = {
            "pair": [int(rows.pair[0]), int(rows.pair[1])],
            "names": list(rows.names),
            "contact_force_N": force,
            "penalty_Pa_per_m": rows.penalty_Pa_per_m,
            "candidate_points": int(sel.sum()),
            "active_points": int(np.sum(pk > 0)),
            "max_initial_overlap_adjusted_m": rows.max_adjusted_overlap_m,
        }
        if force <= 0:
            rec.update(
                line_load_N_per_m=0.0,
                line_load_max_N_per_m=0.0,
                peak_pressure_Pa=0.0,
                hertz_peak_pressure_Pa=0.0,
                hertz_half_width_m=0.0,
                hertz_max_von_mises_Pa=0.0,
            )
            out.append(rec)
            continue
        # facet-averaged pressure (the raw Gauss-point peak is noisy)
        uf, inv = np.unique(rows.slave_facet, return_inverse=True)
        pf = np.bincount(inv, weights=pk * wk) / np.bincount(inv, weights=wk)
        # line load: force per length of the contact line in bins along the strand, away from the ends
        s = _strand_coordinate(xk, info)
        mid = (_end_distance(xk, info) >= band_m) & (pk > 0)
        q_mean = q_max = None  # None: contact too short to define a line load (a point-like patch)
        if mid.any():
            nb = max(1, int(math.ceil((s[mid].max() - s[mid].min()) / h_bin)))
            edges = np.linspace(s[mid].min(), s[mid].max() + 1e-12, nb + 1)
            ib = np.clip(np.searchsorted(edges, s[mid], side="right") - 1, 0, nb - 1)
            Fb = np.bincount(ib, weights=(pk * wk)[mid], minlength=nb)
            cen = np.stack([np.bincount(ib, weights=(pk * wk)[mid] * xk[mid, c], minlength=nb) for c in range(3)], 1)
            ok = Fb > 0
            cen[ok] = cen[ok] / Fb[ok, None]
            c_ok = cen[ok]
            if c_ok.shape[0] >= 2:
                seg = np.linalg.norm(np.diff(c_ok, axis=0), axis=1)
                L = float(seg.sum()) * c_ok.shape[0] / (c_ok.shape[0] - 1)
                q_mean = float(Fb.sum()) / L
                lb = np.empty(c_ok.shape[0])
                lb[1:-1] = 0.5 * (seg[1:] + seg[:-1])
                lb[0], lb[-1] = seg[0], seg[-1]
                q_max = float(np.max(Fb[ok] / lb))
        rec.update(line_load_N_per_m=q_mean, line_load_max_N_per_m=q_max, peak_pressure_Pa=float(pf.max()))
        R1 = s_slave.radius_m
        R2 = s_master.radius_m if s_master is not None else None
        wi = {w_["name"]: w_ for w_ in info.get("wires", [])}
        a_, b_ = wi.get(rows.names[0], {}), wi.get(rows.names[1], {})
        crossing = a_.get("direction") and b_.get("direction") and a_["direction"] != b_["direction"]
        rec["contact_type"] = "crossing" if crossing else "line"
        if crossing and R1 and R2:
            # cross-laid wires touch in separate patches: Hertz point contact of crossed cylinders
            # (Johnson 1985, ch. 4) under the largest patch force; axes cross at beta_1 + beta_2
            from scipy.sparse import coo_matrix
            from scipy.sparse.csgraph import connected_components
            from scipy.spatial import cKDTree

            from ropefem.reference.hertz import crossed_cylinders

            on = pk > 0
            xa, fa = xk[on], (pk * wk)[on]
            pp = cKDTree(xa).query_pairs(h_bin, output_type="ndarray")
            g = (
                coo_matrix((np.ones(len(pp)), (pp[:, 0], pp[:, 1])), shape=(xa.shape[0],) * 2)
                if len(pp)
                else coo_matrix((xa.shape[0],) * 2)
            )
            ncomp, lab = connected_components(g, directed=False)
            Fp = np.bincount(lab, weights=fa, minlength=ncomp)
            theta = float(a_.get("lay_angle_rad", 0.0) + b_.get("lay_angle_rad", 0.0))
            rec.update(
                line_load_N_per_m=None,
                line_load_max_N_per_m=None,
                patches=int(ncomp),
                max_patch_force_N=float(Fp.max()),
                crossing_angle_rad=theta,
            )
            if theta > 1e-3:
                pc = crossed_cylinders(
                    float(Fp.max()), R1, R2, theta, s_slave.E_Pa, s_slave.nu, s_master.E_Pa, s_master.nu
                )
                rec.update(
                    hertz_peak_pressure_Pa=pc.peak_pressure_Pa,
                    hertz_semi_axes_m=list(pc.semi_axes_m),
                    hertz_half_width_m=None,
                    hertz_max_von_mises_Pa=None,
                )
                # first yield of an elliptical Hertz contact at p0 ~ 1.60 Y for nu = 0.3
                # (Johnson 1985, ch. 6, axisymmetric case; elliptical contacts are close to it)
                if pc.peak_pressure_Pa > 1.60 * mat["yield_strength_Pa"]:
                    flags.append(
                        _plasticity_flag(
                            rows.names,
                            "hertz_peak_pressure_Pa",
                            "crossing-wire Hertz pressure beyond first yield (p0 > 1.60 Y)",
                            mat["yield_strength_Pa"],
                        )
                    )
                    rec["hertz_peak_pressure_Pa"] = None
            else:
                rec.update(hertz_peak_pressure_Pa=None, hertz_half_width_m=None, hertz_max_von_mises_Pa=None)
        elif q_mean and R1 and R2:
            hz = line_contact(q_mean, R1, R2, s_slave.E_Pa, s_slave.nu, s_master.E_Pa, s_master.nu)
            rec.update(
                hertz_peak_pressure_Pa=hz.peak_pressure_Pa,
                hertz_half_width_m=hz.half_width_m,
                hertz_max_von_mises_Pa=hz.max_von_mises_Pa,
                hertz_max_von_mises_depth_m=hz.depth_max_von_mises_m,
            )
            if hz.max_von_mises_Pa > mat["yield_strength_Pa"]:
                flags.append(
                    _plasticity_flag(
                        rows.names,
                        "hertz_max_von_mises_Pa",
                        "Hertz subsurface von Mises above the yield strength",
                        mat["yield_strength_Pa"],
                    )
                )
                rec["hertz_max_von_mises_Pa"] = None
        else:
            rec.update(hertz_peak_pressure_Pa=None, hertz_half_width_m=None, hertz_max_von_mises_Pa=None)
        out.append(rec)
    return out, flags


def _plasticity_flag(names: Sequence[str], quantity: str, what: str, yield_Pa: float) -> dict[str, Any]:
    """A flag for a contact result withheld because linear elasticity does not hold there."""
    return {
        "where": f"contact {names[0]}/{names[1]}",
        "quantity": quantity,
        "reason": f"{what}: local plasticity, linear elasticity not valid there",
        "yield_strength_Pa": yield_Pa,
    }


# --------------------------------------------------------------------------- driver


def solve_case(
    case: dict[str, Any],
    mesh: Any,
    axial_force_N: float | None = None,
    progress: bool = True,
    warm: dict[str, Any] | None = None,
) -> FieldSolution:
    """Solve a validated strand case on its ``geometry.StrandMesh`` (see docs/architecture.md).

    ``axial_force_N`` overrides ``case['load']['axial_force_N']``.  Raises ``NewtonError`` when the
    contact iteration does not converge and ``SolverError`` when a linear solve fails.

    ``warm``: a dict owned by the caller and shared by the solves of one load sweep on the same
    mesh and case; each solve leaves its converged active set there and the next one starts from
    it (see :func:`ropefem.fem.newton.solve_contact`).  The converged answer is the same within
    the solver tolerances; only the iteration count drops.
    """
    from . import bcs
    from .post import axial_force, principal, quadrature, stresses, von_mises

    say = status if progress else (lambda *_a, **_k: None)
    T: dict[str, float] = {}
    t0 = time.perf_counter()
    ct, sv, ld, mat = case["contact"], case["solver"], case["load"], case["material"]
    info = mesh.info
    # the load-independent part (mesh, K, contact operator, solver) is shared by the levels of a
    # sweep: 19 s of setup, assembly and contact search per level on the 1.1 M-DOF 1x36
    pkey = (
        str(getattr(mesh, "msh_path", "")),
        json.dumps({k: case[k] for k in ("contact", "solver", "material")}, sort_keys=True, default=str),
        bool(ld["gravity"]),
    )
    cached = warm.get("prepared") if warm is not None else None
    if cached is not None and cached[0] == pkey:
        pp = cached[1]
        T.update({"setup_s": 0.0, "assembly_s": 0.0, "contact_search_s": 0.0, "reused_from_previous_level": 1.0})
        say("solve: mesh, stiffness, contact operator and solver reused from the previous level")
    else:
        pp = _prepare_problem(case, mesh, say, T)
        if warm is not None:
            warm["prepared"] = (pkey, pp)
    skm, body_elem, bodies, ndup, order, basis = pp.skm, pp.body_elem, pp.bodies, pp.ndup, pp.order, pp.basis
    E_elem, nu_elem, K, f, h, search, pairs, op = pp.E_elem, pp.nu_elem, pp.K, pp.f, pp.h, pp.search, pp.pairs, pp.op
    fric, solve_contact, solver, newton_kw = pp.fric, pp.solve_contact, pp.solver, pp.newton_kw
    # ---- supports, loads, Newton
    ctl, bc_meta = bcs.strand_controls(basis, info, ld, axial_force_N)
    if pp.rigid_sheave:
        sheave_id = [b["id"] for b in bodies if b["kind"] == "sheave"][0]
        sd = np.unique(basis.element_dofs[:, body_elem == sheave_id])
        ctl.fixed = np.unique(np.concatenate([ctl.fixed, sd]))
    from ropefem.progress import NewtonBar

    prog = NewtonBar(sv["max_newton_iterations"], enabled=progress)
    wkey = (str(getattr(mesh, "msh_path", "")), basis.N, op.nrows)
    start = warm.get("state") if warm is not None and warm.get("key") == wkey else None
    # the load magnitude of this solve: a warm start's field is scaled by the ratio (linear
    # predictor; measured on the 81 k-DOF 1x36 going 50 -> 33 kN: 6 Newton steps either way, CG
    # work -28 %)
    load = (
        axial_force_N
        if axial_force_N is not None
        else (ld["axial_force_N"] if ld["axial_force_N"] is not None else ld["axial_displacement_m"])
    )
    cols = None
    if start:
        ratio = float(load) / start[2] if load and start[2] else 1.0
        cols = [None if c is None else c * ratio for c in start[1]] if start[1] else None
    try:
        res = solve_contact(
            K,
            f,
            op,
            ctl,
            solver,
            max_iter=sv["max_newton_iterations"],
            rtol=sv.get("newton_rtol", 1e-6),
            init_active=start[0] if start else None,
            init_columns=cols,
            progress=prog,
            **newton_kw,
        )
    finally:
        prog.close()
    if warm is not None and res.converged:
        warm["key"], warm["state"] = wkey, (res.active, res.columns, float(load or 0.0))
    T["newton_assembly_s"] = res.timings["assembly_s"]
    T["solve_s"] = res.timings["solve_s"]
    T["linear_solves"] = len(res.linear_info)
    T["cg_iterations"] = int(sum(int(i.get("iterations", 0)) for i in res.linear_info))
    T["linear_setup_s"] = float(sum(float(i.get("setup_s", 0.0)) for i in res.linear_info))
    say(
        f"solve: {getattr(solver, 'name', sv['linear_solver'])}, {res.iterations} Newton steps, "
        f"{T['linear_solves']} linear solves, {T['cg_iterations']} CG iterations"
    )
    if not res.converged:
        raise NewtonError(f"contact Newton did not converge in {res.iterations} iterations", res.history)
    u = res.u

    # ---- post-processing
    t = time.perf_counter()
    sig = stresses(basis, u, E_elem, nu_elem, 2)
    vm = von_mises(sig)
    s1 = principal(sig)[..., 0]
    q = quadrature(basis, 2)
    strand_d = float(info.get("strand_diameter_m") or 0.0)
    L = _strand_length(info)
    band = min(2.0 * strand_d, 0.25 * L) if strand_d else 0.1 * L
    dist_end = _end_distance(q.x.reshape(-1, 3), info).reshape(q.dV.shape)
    straight = (info.get("placement") or {}).get("kind", "straight") == "straight"
    e0 = info["ends"]["end0"]
    axis = -np.asarray(e0["axis"], float)
    origin = np.asarray(e0["point_m"], float)
    s_q = _strand_coordinate(q.x.reshape(-1, 3), info).reshape(q.dV.shape)
    if straight:
        s_mid = 0.5 * L
    else:  # middle of the strand between its two end centres, in the same coordinate
        ends = np.array([info["ends"]["end0"]["point_m"], info["ends"]["end1"]["point_m"]], float)
        s_mid = float(np.mean(_strand_coordinate(ends, info)))
    ys = mat["yield_strength_Pa"]
    wires, flags = [], []
    for b in bodies:
        emask = body_elem == b["id"]
        if b["kind"] == "wire":
            if straight:
                F = axial_force(q, sig, axis, origin, s_mid, max(h, 0.05 * L), emask)
            else:
                # section at mid-wrap, normal = strand tangent there (finite difference of the coordinate)
                xm = q.x[emask].reshape(-1, 3)
                sm = s_q[emask].ravel()
                near = np.abs(sm - s_mid) < 2 * h
                c = xm[near].mean(axis=0)
                tdir = np.linalg.lstsq(np.c_[sm[near] - s_mid, np.ones(near.sum())], xm[near] - c, rcond=None)[0][0]
                tdir /= np.linalg.norm(tdir)
                F = axial_force(q, sig, tdir, c, 0.0, max(h, 0.02 * L), emask)
        else:
            F = None
        keep = emask[:, None] & (dist_end >= band)
        if not keep.any():
            keep = emask[:, None] & np.ones_like(dist_end, dtype=bool)
        vals = np.where(keep, vm, -np.inf)
        i = int(np.argmax(vals))
        e, k = np.unravel_index(i, vals.shape)
        vmax, loc = float(vm[e, k]), q.x[e, k]
        allmax = float(np.max(np.where(emask[:, None], vm, -np.inf)))
        p_vals = np.where(keep, s1, -np.inf)
        ip = int(np.argmax(p_vals))
        ep, kp = np.unravel_index(ip, p_vals.shape)
        rec = {
            "id": b["id"],
            "name": b["name"],
            "layer": b["layer"],
            "axial_force_N": F,
            "max_von_mises_Pa": vmax,
            "location_m": loc.tolist(),
            "max_principal_Pa": float(s1[ep, kp]),
            "max_principal_location_m": q.x[ep, kp].tolist(),
        }
        if vmax > ys:
            flags.append(
                {
                    "where": b["name"],
                    "quantity": "max_von_mises_Pa, max_principal_Pa",
                    "reason": "von Mises above the yield strength: linear elasticity not valid",
                    "yield_strength_Pa": ys,
                    "location_m": loc.tolist(),
                }
            )
            rec["max_von_mises_Pa"] = None
            rec["max_principal_Pa"] = None
        elif allmax > ys:
            flags.append(
                {
                    "where": f"{b['name']} end zone (within {band:.3g} m of an end)",
                    "quantity": "max_von_mises_Pa",
                    "reason": "von Mises above the yield strength at the clamped/loaded end (boundary-condition "
                    "artefact); linear elasticity not valid there",
                    "yield_strength_Pa": ys,
                }
            )
        wires.append(rec)
    layer_of = np.array([b["layer"] for b in bodies])
    pair_res, pflags = _pair_results(op, u, info, band, mat, 2 * h)
    if fric is not None:
        from .friction import pair_friction_summary

        for rec_, fx in zip(pair_res, pair_friction_summary(op, fric, res)):
            ql, ratio = rec_.get("line_load_N_per_m"), fx["tangential_to_normal_ratio"]
            fx["tangential_line_load_N_per_m"] = ql * ratio if ql is not None and ratio is not None else None
            rec_.update(fx)
    flags += pflags
    U = res.amplitudes.get("axial", 0.0)
    total_contact = float(np.sum(op.pressure(u) * op.w)) if op.nrows else 0.0
    out = {
        "case": case.get("name"),
        "dofs": int(basis.N),
        "order": order,
        "elements": int(skm.t.shape[1]),
        "bodies": len(bodies),
        "duplicated_shared_vertices": ndup,
        "newton_iterations": res.iterations,
        "converged": res.converged,
        "newton_history": [{k: v for k, v in h_.items()} for h_ in res.history],
        "applied_axial_force_N": ctl.value[0] if ctl.kind[0] == "force" else res.reactions["axial"],
        "reaction_force_N": res.reactions["axial"],
        "axial_displacement_m": U,
        "strand_length_m": L,
        "axial_strain": U / L,
        "end_torque_Nm": res.reactions.get("twist", 0.0),
        "end_rotation_rad": res.amplitudes.get("twist", 0.0),
        "end_rotation": ld["end_rotation"],
        "wires": wires,
        "contact_pairs": pair_res,
        "flags": flags,
        "contact": {
            "pairs_found": len(pairs),
            "pairs_built": len(op.pairs),
            "points": op.nrows,
            "search_distance_m": search,
            "penalty_factor": ct["penalty_factor"],
            "penalty_Pa_per_m": sorted({r.penalty_Pa_per_m for r in op.pairs}),
            "total_normal_force_N": total_contact,
            "formulation": "Gauss-point-to-surface penalty, one pass (slave = higher body id; sheave master), "
            "frictionless, small sliding",
        },
        "evaluation": {"end_band_m": band, "section_station_m": s_mid, "element_size_m": h},
        "supports": bc_meta,
        "linear_solver": sv["linear_solver"],
    }
    if fric is not None:
        out["contact"]["formulation"] = out["contact"]["formulation"].replace(
            "frictionless", "Coulomb friction (regularised stick-slip, return map)"
        )
        out["contact"]["friction"] = {
            "mu_wire_wire": ct["mu_wire_wire"],
            "mu_wire_sheave": ct["mu_wire_sheave"],
            "load_increments": int(ct.get("friction_load_steps", 4)),
            "tangential_penalty_ratio": ct.get("tangential_penalty_ratio", 1.0),
            "tangential_penalty_Pa_per_m": sorted({float(x) for x in np.unique(fric.eps_t)}),
            "linear_solver": "SuperLU (unsymmetric frictional tangent)",
            "increments": res.increments,
            "stick_points": int(np.sum(res.status == 1)),
            "slip_points": int(np.sum(res.status == 2)),
        }
    if straight:
        # strain in the middle of the strand from the core's mean axial displacement (no end effects)
        core = np.nonzero(body_elem == 0)[0]
        from .post import vertex_displacement

        uv = vertex_displacement(basis, u)
        vid = np.unique(skm.t[:, core])
        s_v = (skm.p[:, vid].T - origin) @ axis
        ua = uv[vid] @ axis
        lo, hi = np.abs(s_v - 0.25 * L) < 0.05 * L, np.abs(s_v - 0.75 * L) < 0.05 * L
        if lo.any() and hi.any():
            out["axial_strain_mid"] = float((ua[hi].mean() - ua[lo].mean()) / (s_v[hi].mean() - s_v[lo].mean()))

            # twist rates between L/4 and 3L/4 from the mean rotation (e_theta . u)/r about the strand
            # axis: of the first helical layer's vertices (the strand's unwinding, Costello's tau_s)
            # and of the core's outer vertices (with frictionless contact the core may turn
            # differently: normal contact forces through its axis put no torque on it)
            def _twist(vids, min_frac):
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

            layer1 = [b["id"] for b in bodies if b["layer"] == 1]
            if layer1:
                v1 = np.unique(skm.t[:, np.isin(body_elem, layer1)])
                out["twist_mid_rad_per_m"] = _twist(v1, 0.0)
            out["core_twist_mid_rad_per_m"] = _twist(vid, 0.5)
    T["post_s"] = time.perf_counter() - t
    T["total_s"] = time.perf_counter() - t0
    results = _sig(out)
    return FieldSolution(
        results=results,
        timings={k: round(v, 3) for k, v in T.items()},
        basis=basis,
        u=u,
        body_elem=body_elem,
        E_elem=E_elem,
        nu_elem=nu_elem,
        layer_elem=layer_of[body_elem],
        contact=op,
        sigma=sig,
    )


def _prepare_problem(case: dict[str, Any], mesh: Any, say: Callable[..., Any], T: dict[str, float]) -> SimpleNamespace:
    """Everything of a solve that does not depend on the load magnitude: the bodies, the basis,
    K and the load vector of gravity, the contact operator (and friction rows), the linear solver.
    ``solve_case`` keeps it in its ``warm`` dict, so the levels of a load sweep reuse it."""
    from skfem import Basis, ElementTetP1, ElementTetP2, ElementVector

    from . import contact
    from .assembly import body_force_vector, elasticity_matrix
    from .newton import solve_contact as newton_solve
    from .solvers import get_solver, rigid_body_modes

    t0 = time.perf_counter()
    ct, sv, ld, mat = case["contact"], case["solver"], case["load"], case["material"]
    info = mesh.info
    skm = mesh.load_skfem()
    body_elem, bodies = body_layout(skm)
    skm, ndup = separate_bodies(skm, body_elem)
    order = int(sv["order"])
    basis = Basis(skm, ElementVector(ElementTetP2() if order == 2 else ElementTetP1()), intorder=2)
    E_elem, nu_elem, rho = _material(case, bodies, body_elem)
    T["setup_s"] = time.perf_counter() - t0
    say(f"solve: {len(bodies)} bodies, P{order}, {basis.N} DOFs")

    t = time.perf_counter()
    K = elasticity_matrix(basis, E_elem, nu_elem)
    f = np.zeros(basis.N)
    if ld["gravity"]:
        f += body_force_vector(basis, rho)
    T["assembly_s"] = time.perf_counter() - t

    # ---- contact surfaces and pairs
    t = time.perf_counter()
    E_w, nu_w = mat["youngs_modulus_Pa"], mat["poisson_ratio"]
    wires_info = {w["name"]: w for w in info.get("wires", [])}
    surfaces = []
    for b in bodies:
        if b["kind"] == "wire":
            fac = skm.boundaries.get(f"{b['name']}_lateral")
            d = wires_info.get(b["name"], {}).get("diameter_m")
            if fac is not None and len(fac):
                surfaces.append(
                    contact.Surface(b["name"], b["id"], np.asarray(fac), E_w, nu_w, 0.5 * d if d else None, "wire")
                )
        else:
            fac = skm.boundaries.get("sheave_groove")
            rg = (info.get("placement") or {}).get("groove_radius_m")
            if fac is not None and len(fac):
                surfaces.append(
                    contact.Surface(
                        "sheave_groove",
                        b["id"],
                        np.asarray(fac),
                        mat["sheave_youngs_modulus_Pa"],
                        mat["sheave_poisson_ratio"],
                        -rg if rg else None,
                        "sheave",
                    )
                )
    all_f = np.concatenate([s.facets for s in surfaces])
    h = contact._mean_edge(skm, all_f)
    search = ct.get("search_distance_m") or 0.5 * h
    nrm, ar = contact.outward_normals(skm, all_f)
    vn = contact.vertex_normals(skm, all_f, nrm)
    rigid_sheave = ct.get("sheave", "deformable") == "rigid" and any(b["kind"] == "sheave" for b in bodies)
    if rigid_sheave:  # the sheave body is held entirely (inert); the wires meet the exact torus groove
        surfaces = [s_ for s_ in surfaces if s_.kind != "sheave"]
    pairs = contact.find_pairs(skm, surfaces, search)
    rows = []
    if rigid_sheave:
        pl = info["placement"]
        groove = contact.RigidGroove(
            center=tuple(pl["sheave_center_m"]),
            axis=tuple(pl["sheave_axis"]),
            pitch_radius_m=float(pl.get("groove_centre_radius_m") or pl["pitch_radius_m"]),
            groove_radius_m=float(pl["groove_radius_m"]),
        )
        for s_ in surfaces:
            r = contact.build_rigid(
                skm,
                basis,
                s_,
                groove,
                search_m=search,
                penalty_factor=ct["penalty_factor"],
                order=order,
                curvature=ct.get("curvature_correction", True),
                vn=vn,
                name="rigid_groove",
            )
            if r is not None:
                r.surfaces = (
                    s_,
                    contact.Surface(
                        "rigid_groove",
                        -1,
                        np.zeros(0, dtype=np.int64),
                        mat["sheave_youngs_modulus_Pa"],
                        mat["sheave_poisson_ratio"],
                        -float(pl["groove_radius_m"]),
                        "sheave",
                    ),
                )
                rows.append(r)
    for i, j in pairs:
        r = contact.build_pair(
            skm,
            basis,
            surfaces[i],
            surfaces[j],
            search_m=search,
            penalty_factor=ct["penalty_factor"],
            order=order,
            curvature=ct.get("curvature_correction", True),
            vn=vn,
        )
        if r is not None:
            rows.append(r)
    op = contact.assemble_operator(rows, basis.N)
    T["contact_search_s"] = time.perf_counter() - t
    say(f"solve: {len(op.pairs)} contact pairs, {op.nrows} contact points, search distance {search * 1e3:.3g} mm")
    fric = None
    solve_contact: Callable[..., Any] = newton_solve
    if ct.get("friction"):
        # Coulomb friction (ropefem.fem.friction): tangential rows on the same contact points, mu per
        # pair kind, load in increments; its driver has solve_contact's signature and replaces it
        # below (the linear-solver choice is then ignored: the frictional tangent is unsymmetric, SuperLU)
        from .friction import build_friction, frictional_driver, mu_per_row

        fric = build_friction(
            op,
            mu_per_row(op, ct["mu_wire_wire"], ct["mu_wire_sheave"]),
            tangential_penalty_factor=ct.get("tangential_penalty_ratio", 1.0),
            ref=-np.asarray(info["ends"]["end0"]["axis"], float),
        )
        solve_contact = frictional_driver(fric, int(ct.get("friction_load_steps", 4)))
        say(f"solve: Coulomb friction, {ct.get('friction_load_steps', 4)} load increments, direct solver")

    opts: dict[str, Any] = {"rtol": sv["rtol"]}
    newton_kw: dict[str, Any] = {}
    if sv["linear_solver"] != "direct":
        # global rigid-body modes as near-nullspace (per-body rotation centres were tried: more
        # CG iterations, 86-122 vs 61-110 on the 13k-DOF U&J strand)
        opts["B"] = rigid_body_modes(basis)
        if order == 2:  # lets 'auto' pick the P2 -> P1 p-multigrid preconditioner (about 2x faster than plain AMG)
            opts["basis"] = basis
    if (
        op.nrows
        and fric is None
        and sv["linear_solver"] in ("auto", "contact-amg")
        and (sv["linear_solver"] == "contact-amg" or basis.N > 60_000)
    ):
        # penalty contact between many bodies: plain SA aggregates straddle the wires and CG
        # stalls (143 vs 15 iterations on the coarse 1x36); aggregate body by body instead
        # (ropefem.fem.contact_solvers, docs/fem-contact.md "Contact solver at scale")
        from .contact_solvers import ContactAMGSolver, node_bodies

        solver = ContactAMGSolver(node_body=node_bodies(skm.t, body_elem, skm.p.shape[1]), **opts)
        # penalty x 0.1, x 0.3 in the first two steps of a cold solve: 11 instead of 13 Newton steps
        # on the 1.14 M-DOF 1x36, same answer (docs/benchmarks.md, "Contact solver at scale")
        newton_kw = {"loose_rtol": 1e-4, "bordered": True, "penalty_path": (0.1, 0.3)}
    else:
        solver = get_solver(sv["linear_solver"], **opts)
    return SimpleNamespace(
        skm=skm,
        body_elem=body_elem,
        bodies=bodies,
        ndup=ndup,
        order=order,
        basis=basis,
        E_elem=E_elem,
        nu_elem=nu_elem,
        K=K,
        f=f,
        h=h,
        search=search,
        pairs=pairs,
        op=op,
        fric=fric,
        solve_contact=solve_contact,
        rigid_sheave=rigid_sheave,
        solver=solver,
        newton_kw=newton_kw,
    )
