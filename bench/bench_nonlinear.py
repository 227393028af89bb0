"""Geometrically nonlinear assembly: one St Venant-Kirchhoff residual-and-tangent assembly
(``ropefem.fem.nonlinear.SVKElasticity.tangent``: f_int and K_T in one pass) against the linear
``elasticity_matrix`` on the same P2 mesh and the same reused ``ElasticityPattern``.

Mesh: the unit-cube box (10 mm edge) as ``MeshTet.init_tensor`` with n^3 cubes, 6 tets each, P2
(3 (2n+1)^3 DOFs); steel E = 200 GPa, nu = 0.3. The displacement is a smooth field with ~5 %
displacement gradients (a state away from u = 0, so every term of the kernel works). Timed,
each best of ``REPEAT`` in the same process after an untimed call: the pattern (once per mesh,
shown apart), ``elasticity_matrix``, ``tangent`` (f_int + K_T, 11-point rule) and
``internal_force`` alone; DOF/s = DOFs / wall seconds of one call. Each size runs in its own
process (clean peak RSS). Wall and CPU (process, all threads) seconds are both written: the
machine is shared, so wall times carry the other users' load.

``run(out_dir)`` writes ``bench_nonlinear.json`` and ``bench_nonlinear.md``; env
``ROPEFEM_BENCH_NL_SIZES`` (e.g. ``"8,16,34"``, cubes per edge) overrides the size list.
Target: >= 100 k DOF/s for the tangent at ~1 M DOFs.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ropefem.io import write_json, write_text

ROOT = Path(__file__).resolve().parents[1]
#: cubes per edge: 15 k, 108 k, 352 k and 986 k DOFs
DEFAULT_SIZES = [8, 16, 24, 34]
REPEAT = 2
#: peak RSS per million DOFs (GiB) for the memory check: measured 2.0 at 0.99 M (both matrices held), with margin
GIB_PER_MDOF = 3.0


def _best(fn, repeat: int = REPEAT) -> tuple[float, float, Any]:
    """(best wall s, its CPU s, last result) of ``fn()`` over ``repeat`` calls."""
    best = (float("inf"), 0.0)
    out = None
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        w = time.perf_counter() - t
        if w < best[0]:
            best = (w, time.process_time() - c)
    return best[0], best[1], out


def _case(n: int) -> dict:
    """Time one size (runs inside the child process)."""
    from skfem import ElementTetP2, ElementVector, MeshTet

    from ropefem.fem import _kernels
    from ropefem.fem.assembly import ElasticityPattern, dof_only_basis, elasticity_matrix, node_coordinates
    from ropefem.fem.nonlinear import SVKElasticity

    a = 1e-2
    mesh = MeshTet.init_tensor(*[np.linspace(0.0, a, n + 1)] * 3)
    b = dof_only_basis(mesh, ElementVector(ElementTetP2()))
    t = time.perf_counter()
    pat = ElasticityPattern.from_basis(b)
    t_pat = time.perf_counter() - t
    X = node_coordinates(b) / a
    u = 0.05 * a * np.stack([np.sin(X[1]) + X[0] * X[2], X[0] ** 2 - X[2], np.cos(X[0] + X[1]) - 1.0]).T.ravel()
    model = SVKElasticity(b, 200e9, 0.3, pat)
    model.tangent(u)  # untimed: first-touch of the kernels' buffers (compilation is cached on disk)
    elasticity_matrix(b, 200e9, 0.3, pattern=pat)
    w_lin, c_lin, K0 = _best(lambda: elasticity_matrix(b, 200e9, 0.3, pattern=pat))
    del K0
    w_nl, c_nl, fK = _best(lambda: model.tangent(u))
    nnz = int(fK[1].nnz)
    del fK
    w_f, c_f, _ = _best(lambda: model.internal_force(u))
    N = int(b.N)
    return {
        "cubes_per_edge": n,
        "dofs": N,
        "elements": int(mesh.t.shape[1]),
        "nnz": nnz,
        "threads": _kernels.num_threads(),
        "pattern_s": round(t_pat, 3),
        "linear_wall_s": round(w_lin, 3),
        "linear_cpu_s": round(c_lin, 3),
        "linear_dof_per_s": round(N / w_lin),
        "tangent_wall_s": round(w_nl, 3),
        "tangent_cpu_s": round(c_nl, 3),
        "tangent_dof_per_s": round(N / w_nl),
        "force_wall_s": round(w_f, 3),
        "force_dof_per_s": round(N / w_f),
        "min_det_F": round(float(model.min_det_F), 4),
        "peak_rss_GiB": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20, 2),
    }


def _avail_gib() -> float:
    with open("/proc/meminfo") as fh:
        info = {ln.split(":")[0]: float(ln.split()[1]) for ln in fh}
    return info["MemAvailable"] / 2**20


def _sizes() -> list[int]:
    spec = os.environ.get("ROPEFEM_BENCH_NL_SIZES")
    return [int(s) for s in spec.split(",")] if spec else DEFAULT_SIZES


def _child(code: str, env: dict) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT)


def _measure(sizes: list[int], env: dict, max_gib: float) -> tuple[list[dict], list[dict]]:
    results, skipped = [], []
    for n in sizes:
        dofs = 3 * (2 * n + 1) ** 3
        need = GIB_PER_MDOF * dofs / 1e6 + 0.5
        if need > min(max_gib, _avail_gib() - 2.0):
            why = f"needs ~{need:.1f} GiB, limit {max_gib} GiB, available {_avail_gib():.1f} GiB"
            skipped.append({"cubes_per_edge": n, "dofs": dofs, "why": why})
            continue
        print(f"  P2 box {n}^3 cubes, {dofs} DOFs ...", flush=True)
        p = _child(f"import json, bench.bench_nonlinear as b; print('@@' + json.dumps(b._case({n})))", env)
        line = [ln for ln in p.stdout.splitlines() if ln.startswith("@@")]
        if p.returncode != 0 or not line:
            skipped.append({"cubes_per_edge": n, "dofs": dofs, "why": p.stderr.strip()[-400:]})
            continue
        r = json.loads(line[0][2:])
        print(
            f"    linear {r['linear_wall_s']} s ({r['linear_dof_per_s']} DOF/s), tangent {r['tangent_wall_s']} s "
            f"({r['tangent_dof_per_s']} DOF/s), force {r['force_wall_s']} s, RSS {r['peak_rss_GiB']} GiB",
            flush=True,
        )
        results.append(r)
    return results, skipped


def _markdown(results: list[dict], skipped: list[dict], load) -> list[str]:
    lines = [
        "# SVK residual + tangent assembly vs linear elasticity_matrix (P2 box, pattern reused)",
        "",
        f"load average at the end: {', '.join(f'{x:.2f}' for x in load)} on {os.cpu_count()} cores",
        "",
        "| DOFs | tets | nnz | threads | pattern s | linear s (CPU) | linear DOF/s | tangent s (CPU) "
        "| tangent DOF/s | f_int s | f_int DOF/s | peak RSS GiB |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in results:
        lines.append(
            f"| {r['dofs']} | {r['elements']} | {r['nnz']} | {r['threads']} | {r['pattern_s']} "
            f"| {r['linear_wall_s']} ({r['linear_cpu_s']}) | {r['linear_dof_per_s']} "
            f"| {r['tangent_wall_s']} ({r['tangent_cpu_s']}) | {r['tangent_dof_per_s']} "
            f"| {r['force_wall_s']} | {r['force_dof_per_s']} | {r['peak_rss_GiB']} |"
        )
    for s in skipped:
        lines.append(f"\nskipped {s['dofs']} DOFs: {s['why']}")
    return lines + [""]


def run(out_dir: Path, sizes: list[int] | None = None, max_gib: float = 12.0) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    _child("import bench.bench_nonlinear as b; b._case(2)", env)  # numba compiles and caches once, untimed
    results, skipped = _measure(sizes or _sizes(), env, max_gib)
    load = os.getloadavg()
    summary = {
        "cases": results,
        "skipped": skipped,
        "loadavg_1_5_15": [round(x, 2) for x in load],
        "cpu_count": os.cpu_count(),
        "target": "tangent (f_int + K_T) >= 100k DOF/s at ~1M P2 DOFs",
    }
    write_json(out_dir / "bench_nonlinear.json", summary)
    write_text(out_dir / "bench_nonlinear.md", "\n".join(_markdown(results, skipped, load)))
    keys = ("dofs", "linear_dof_per_s", "tangent_dof_per_s", "force_dof_per_s", "peak_rss_GiB")
    return {"cases": [{k: r[k] for k in keys} for r in results], "skipped": len(skipped)}


if __name__ == "__main__":
    run(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "results" / "bench")
