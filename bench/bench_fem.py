"""FE-core performance: plain linear-elastic solves on a gmsh-meshed straight wire (cylinder).

A steel cylinder (radius 2.5 mm, length 40 mm; E = 200 GPa, nu = 0.3) is clamped at z = 0
(every DOF of the face, edge DOFs included) and pulled by a uniform traction giving 10 kN at
z = L. Each case runs in its own Python process (clean peak RSS), with one BLAS thread:

* ``fast``: ``ropefem.fem.assembly.elasticity_matrix`` + ``apply_dirichlet`` + ``get_solver``
  (``p-multigrid`` for P2, ``amg-cg`` for P1), rtol 1e-8;
* ``skfem``: the straightforward path: ``linear_elasticity(...).assemble(Basis(...))``
  (default quadrature), ``skfem.condense``, ``pyamg.smoothed_aggregation_solver`` (BSR,
  rigid-body modes, ``coarse_solver='splu'``) + CG, rtol 1e-8 - at a smaller size.

DOF/s = DOFs / (assembly + setup + solve), where assembly includes building the skfem basis,
the sparsity pattern, the matrix and the load vector and imposing the supports; meshing and
reading the mesh are excluded. Wall and CPU (process) seconds are both written: the machine is
shared, so wall times carry the other users' load. Each run is checked against the elementary
solution u_z(L) ~= F L / (E A) (clamped-end effect < 1 % at L/R = 16).

``run(out_dir)`` writes ``bench_fem.json`` and ``bench_fem.md``; env ``ROPEFEM_BENCH_FEM_SIZES``
(e.g. ``"P2:1000000,P1:1000000"``) overrides the size list.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from skfem import Basis, ElementTetP1, ElementTetP2, ElementVector, FacetBasis, LinearForm, MeshTet

from ropefem.io import write_json, write_text

R_M, L_M, E_PA, NU, F_N = 2.5e-3, 40e-3, 200e9, 0.3, 1e4

#: (order, target DOFs, path, threads); smaller first so that a memory check can stop the
#: scaling early; threads None = the default (``ROPEFEM_THREADS``, else min(cpu count, 4)).
#: The 1-thread repeat of the ~1 M P2 case shows what the second core gives.
DEFAULT_CASES = [
    (2, 100_000, "skfem", None),
    (1, 100_000, "skfem", None),
    (2, 100_000, "fast", None),
    (1, 100_000, "fast", None),
    (2, 500_000, "fast", None),
    (2, 1_000_000, "fast", None),
    (2, 1_000_000, "fast", 1),
    (1, 1_000_000, "fast", None),
]
#: peak RSS measured per million DOFs (GiB) used to refuse a case that would not fit
GIB_PER_MDOF = {"fast": 4.0, "skfem": 11.0}


def _mesh(path: Path, h: float) -> None:
    import gmsh

    gmsh.initialize(["-noenv"])
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.model.add("wire")
        gmsh.model.occ.addCylinder(0, 0, 0, 0, 0, L_M, R_M)
        gmsh.model.occ.synchronize()
        gmsh.model.addPhysicalGroup(3, [1], name="wire_0_0")
        gmsh.option.setNumber("Mesh.MeshSizeMin", h)
        gmsh.option.setNumber("Mesh.MeshSizeMax", h)
        gmsh.option.setNumber("Mesh.Algorithm3D", 10)  # HXT
        gmsh.model.mesh.generate(3)
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        gmsh.write(str(path))
    finally:
        gmsh.finalize()


def _mesh_for(order: int, dofs: int, cache: Path) -> Path:
    # P1: DOFs ~ 3 Nv; P2: ~ 3 (Nv + Ne) ~ 24 Nv; gmsh HXT gives Nv ~ V / (0.91 h^3) here
    nv = dofs / (3 if order == 1 else 20.6)
    h = (0.91 * 3.141592653589793 * R_M**2 * L_M / nv) ** (1 / 3)
    path = cache / f"wire_h{h * 1e6:.0f}um.msh"
    if not path.exists():
        _mesh(path, h)
    return path


def _case(order: int, msh: str, path: str) -> dict:
    """One measured solve (runs in a fresh process)."""
    m = MeshTet.load(msh)
    m = m.with_boundaries({"z0": lambda x: x[2] < 1e-9, "z1": lambda x: x[2] > L_M - 1e-9})
    elem = ElementVector(ElementTetP2() if order == 2 else ElementTetP1())
    clock: dict[str, tuple[float, float]] = {}
    t = (time.perf_counter(), time.process_time())
    traction = F_N / (np.pi * R_M**2)
    solve = _solve_fast if path == "fast" else _solve_skfem
    uz, its, N, threads, nnz = solve(m, elem, order, traction, clock, t)
    asm = [sum(clock[k][i] for k in ("basis", "pattern", "matrix", "loads_bcs") if k in clock) for i in (0, 1)]
    tot = [asm[i] + clock["setup"][i] + clock["solve"][i] for i in (0, 1)]
    ref = F_N * L_M / (E_PA * np.pi * R_M**2)
    return {
        "order": order,
        "path": path,
        "threads": int(threads),
        "dofs": int(N),
        "nnz": int(nnz),
        "elements": int(m.t.shape[1]),
        "vertices": int(m.p.shape[1]),
        "iterations": int(its),
        "phases_wall_s": {k: round(v[0], 3) for k, v in clock.items()},
        "phases_cpu_s": {k: round(v[1], 3) for k, v in clock.items()},
        "assembly_wall_s": round(asm[0], 3),
        "assembly_cpu_s": round(asm[1], 3),
        "total_wall_s": round(tot[0], 3),
        "total_cpu_s": round(tot[1], 3),
        "dof_per_s_wall": round(N / tot[0]),
        "dof_per_s_cpu": round(N / tot[1]),
        "peak_rss_GiB": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20, 3),
        "tip_uz_over_FL_EA": round(float(np.mean(uz)) / ref, 5),
    }


def _tick(clock: dict, name: str, t0: tuple[float, float]) -> tuple[float, float]:
    """Book wall and process-CPU seconds since ``t0`` as phase ``name``; the new start."""
    w, c = time.perf_counter(), time.process_time()
    clock[name] = (w - t0[0], c - t0[1])
    return w, c


def _solve_fast(m, elem, order: int, traction: float, clock: dict, t: tuple[float, float]):
    """ropefem's own kernels and solver; (tip u_z, iterations, DOFs, threads, nnz)."""
    # imported here, not at the top: each measured process loads only its own path's libraries
    # (numba kernels here), so that its peak RSS is that path's
    from ropefem.fem.assembly import ElasticityPattern, dof_only_basis, elasticity_matrix, facet_load_vector
    from ropefem.fem.solvers import apply_dirichlet, facet_dofs, get_solver, rigid_body_modes

    b = dof_only_basis(m, elem)  # DOF map only: the fast kernels need no quadrature points
    t = _tick(clock, "basis", t)
    pat = ElasticityPattern.from_basis(b)
    t = _tick(clock, "pattern", t)
    K = elasticity_matrix(b, E_PA, NU, pattern=pat)
    t = _tick(clock, "matrix", t)
    f = facet_load_vector(b, "z1", (0.0, 0.0, traction))  # = LinearForm(t.v) on a FacetBasis (tested)
    D = facet_dofs(b, "z0")
    Kd, fd = apply_dirichlet(K, f, D, copy=False)
    del K
    B = rigid_body_modes(b)
    B[D] = 0.0
    t = _tick(clock, "loads_bcs", t)
    solver = get_solver("p-multigrid" if order == 2 else "amg-cg", B=B, basis=b, rtol=1e-8)
    x, info = solver.solve(Kd, fd)
    # the solver's own setup/solve wall and process-CPU times (solver construction, i.e.
    # the P2 -> P1 interpolation, is counted in setup)
    w, c = time.perf_counter(), time.process_time()
    extra_w = (w - t[0]) - info["setup_s"] - info["solve_s"]
    extra_c = (c - t[1]) - info["setup_cpu_s"] - info["solve_cpu_s"]
    clock["setup"] = (info["setup_s"] + extra_w, info["setup_cpu_s"] + extra_c)
    clock["solve"] = (info["solve_s"], info["solve_cpu_s"])
    uz = x[facet_dofs(b, "z1")[2::3]]
    return uz, info["iterations"], b.N, info.get("threads", 1), Kd.nnz


def _solve_skfem(m, elem, order: int, traction: float, clock: dict, t: tuple[float, float]):
    """The straightforward skfem + pyamg path; (tip u_z, iterations, DOFs, threads, nnz)."""
    # imported here: see _solve_fast
    import pyamg
    from skfem import condense
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    b = Basis(m, elem)
    t = _tick(clock, "basis", t)
    K = linear_elasticity(*lame_parameters(E_PA, NU)).assemble(b)
    t = _tick(clock, "matrix", t)
    f = LinearForm(lambda v, w: traction * v[2]).assemble(FacetBasis(m, elem, facets="z1"))
    D = b.get_dofs("z0").all()
    A, fI, _, I = condense(K, f, D=D)
    p = b.doflocs
    Bm = np.zeros((b.N, 6))
    Bm[0::3, 0] = Bm[1::3, 1] = Bm[2::3, 2] = 1.0
    X, Y, Z = p[0], p[1], p[2]
    Bm[0::3, 3], Bm[1::3, 3] = -Y[0::3], X[1::3]
    Bm[1::3, 4], Bm[2::3, 4] = -Z[1::3], Y[2::3]
    Bm[0::3, 5], Bm[2::3, 5] = Z[0::3], -X[2::3]
    nnz = K.nnz
    del K
    t = _tick(clock, "loads_bcs", t)
    ml = pyamg.smoothed_aggregation_solver(A.tobsr(blocksize=(3, 3)), B=Bm[I], coarse_solver="splu")
    t = _tick(clock, "setup", t)
    res: list[float] = []
    xI = ml.solve(fI, tol=1e-8, accel="cg", residuals=res, maxiter=500)
    t = _tick(clock, "solve", t)
    x = np.zeros(b.N)
    x[I] = xI
    uz = x[b.get_dofs("z1").all("u^3")]
    return uz, len(res) - 1, b.N, 1, nnz


def _avail_gib() -> float:
    with open("/proc/meminfo") as fh:
        info = {ln.split(":")[0]: float(ln.split()[1]) for ln in fh}
    return info["MemAvailable"] / 2**20


def _cases_from_env() -> list[tuple[int, int, str, int | None]]:
    """``ROPEFEM_BENCH_FEM_SIZES="P2:1e6,P2:1e6:fast:1,P1:1e5:skfem"`` (order:DOFs[:path[:threads]])."""
    spec = os.environ.get("ROPEFEM_BENCH_FEM_SIZES")
    if not spec:
        return DEFAULT_CASES
    out = []
    for item in spec.split(","):
        parts = item.split(":")
        path = parts[2] if len(parts) > 2 else "fast"
        thr = int(parts[3]) if len(parts) > 3 else None
        out.append((int(parts[0][-1]), int(float(parts[1])), path, thr))
    return out


def run(out_dir: Path, cases: list[tuple[int, int, str, int | None]] | None = None, max_gib: float = 8.0) -> dict:
    out_dir = Path(out_dir)
    cache = out_dir / "fem_meshes"
    cache.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    _warm_up(cache, env)
    results, skipped = _measure(cases or _cases_from_env(), cache, env, max_gib)
    load = os.getloadavg()
    summary = {
        "cases": results,
        "skipped": skipped,
        "loadavg_1_5_15": [round(x, 2) for x in load],
        "cpu_count": os.cpu_count(),
        "target": "P2 ~1M DOFs >= 30k DOF/s (aim 50k) in <= 12 GiB",
    }
    write_json(out_dir / "bench_fem.json", summary)
    write_text(out_dir / "bench_fem.md", "\n".join(_markdown(results, skipped, load)))
    return {
        "cases": [
            {
                k: r[k]
                for k in (
                    "path",
                    "order",
                    "dofs",
                    "total_wall_s",
                    "dof_per_s_wall",
                    "total_cpu_s",
                    "dof_per_s_cpu",
                    "peak_rss_GiB",
                )
            }
            for r in results
        ],
        "skipped": len(skipped),
    }


def _warm_up(cache: Path, env: dict) -> None:
    """Untimed solves on a tiny mesh: numba compiles the kernels once and caches them on disk,
    so no timed case pays the compilation (~20 s CPU on a clean checkout)."""
    tiny = _mesh_for(2, 20_000, cache)
    warm = f"import bench.bench_fem as b; b._case(2, {str(tiny)!r}, 'fast'); b._case(1, {str(tiny)!r}, 'fast')"
    subprocess.run(
        [sys.executable, "-c", warm], capture_output=True, text=True, env=env, cwd=Path(__file__).resolve().parents[1]
    )


def _measure(cases, cache: Path, env: dict, max_gib: float) -> tuple[list[dict], list[dict]]:
    """Each case in its own process (clean peak RSS); (results, skipped with the reason)."""
    results, skipped = [], []
    for order, dofs, path, thr in cases:
        need = GIB_PER_MDOF[path] * dofs / 1e6 + 0.5
        cenv = dict(env)
        if thr is not None:
            cenv["ROPEFEM_THREADS"] = str(thr)
        if need > min(max_gib, _avail_gib() - 2.0):
            skipped.append(
                {
                    "order": order,
                    "dofs": dofs,
                    "path": path,
                    "why": f"needs ~{need:.1f} GiB, limit {max_gib} GiB, available {_avail_gib():.1f} GiB",
                }
            )
            continue
        msh = _mesh_for(order, dofs, cache)
        print(f"  P{order} ~{dofs} DOFs ({path}, threads {thr or 'default'}) ...", flush=True)
        code = f"import json, bench.bench_fem as b; print('@@' + json.dumps(b._case({order}, {str(msh)!r}, {path!r})))"
        p = subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            env=cenv,
            cwd=Path(__file__).resolve().parents[1],
        )
        line = [ln for ln in p.stdout.splitlines() if ln.startswith("@@")]
        if p.returncode != 0 or not line:
            skipped.append({"order": order, "dofs": dofs, "path": path, "why": p.stderr.strip()[-400:]})
            continue
        r = json.loads(line[0][2:])
        print(
            f"    {r['dofs']} DOFs: {r['total_wall_s']} s wall ({r['dof_per_s_wall']} DOF/s), "
            f"{r['total_cpu_s']} s CPU ({r['dof_per_s_cpu']} DOF/s), {r['peak_rss_GiB']} GiB",
            flush=True,
        )
        results.append(r)
    return results, skipped


def _markdown(results: list[dict], skipped: list[dict], load: tuple[float, float, float]) -> list[str]:
    """The lines of bench_fem.md: totals per case, phases per case, the skipped cases."""
    rows = [
        "| path | P | threads | DOFs | CG its | assembly* wall / CPU (s) | setup wall / CPU (s) "
        "| solve wall / CPU (s) | total wall / CPU (s) | DOF/s wall / CPU | peak RSS (GiB) | u_z/(FL/EA) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        w, c = r["phases_wall_s"], r["phases_cpu_s"]
        rows.append(
            f"| {r['path']} | {r['order']} | {r.get('threads', 1)} | {r['dofs']:,} | {r['iterations']} "
            f"| {r['assembly_wall_s']:.1f} / {r['assembly_cpu_s']:.1f} | {w['setup']:.1f} / {c['setup']:.1f} "
            f"| {w['solve']:.1f} / {c['solve']:.1f} | {r['total_wall_s']:.1f} / {r['total_cpu_s']:.1f} "
            f"| {r['dof_per_s_wall']:,} / {r['dof_per_s_cpu']:,} | {r['peak_rss_GiB']:.2f} "
            f"| {r['tip_uz_over_FL_EA']:.4f} |"
        )
    names = ["basis", "pattern", "matrix", "loads_bcs", "setup", "solve"]
    prow = [
        "| path | P | threads | DOFs | " + " | ".join(f"{n} wall / CPU (s)" for n in names) + " |",
        "|---|---|---|---|" + "---|" * len(names),
    ]
    for r in results:
        w, c = r["phases_wall_s"], r["phases_cpu_s"]
        prow.append(
            f"| {r['path']} | {r['order']} | {r.get('threads', 1)} | {r['dofs']:,} | "
            + " | ".join(f"{w[n]:.2f} / {c[n]:.2f}" if n in w else "-" for n in names)
            + " |"
        )
    rows += [
        "",
        "\\* assembly = basis + pattern + matrix + loads and supports (meshing and reading the mesh "
        "excluded). CPU = process CPU time (all threads).",
        "",
        "Phases:",
        "",
    ] + prow
    md = (
        [
            "# FE core benchmark",
            "",
            f"Shared machine: {os.cpu_count()} cores, load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} "
            "(1/5/15 min) at the end; one BLAS thread. Wall times include the other users' load; CPU "
            "times are this process only (summed over its threads).",
            "",
        ]
        + rows
        + [""]
    )
    if skipped:
        md += ["Skipped:", ""] + [f"- P{s['order']} {s['dofs']} ({s['path']}): {s['why']}" for s in skipped] + [""]
    return md


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="results/bench")
    a = ap.parse_args()
    print(json.dumps(run(Path(a.out)), indent=1))
