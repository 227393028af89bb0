"""Meshing time and peak memory for the shipped strands at their default and a fine size.

Each run is a fresh subprocess with an empty cache (so nothing is reused) that reports its
own wall time and peak resident memory (``ru_maxrss`` of the process, which includes gmsh).
Writes ``mesh_bench.md`` and ``mesh_bench.json`` to ``out_dir``.
``python -m bench --only mesh``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from ropefem.io import write_json, write_text

ROOT = Path(__file__).resolve().parents[1]
CASES = ("1x6", "1x6-sheave", "1x36")
FINE_FACTOR = 1.5  # fine size: 1.5 x the case's elements per diameter

_CHILD = r"""
import json, resource, sys, time
from ropefem.case import load_case
from geometry import build_mesh
case = load_case(sys.argv[1])
case["mesh"]["elements_per_diameter"] *= float(sys.argv[2])
t0 = time.perf_counter()
m = build_mesh(case, cache_dir=sys.argv[3], progress=False)
wall = time.perf_counter() - t0
i = m.info
print(json.dumps({"wall_s": wall, "peak_rss_MiB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "n_elements": i["n_elements"], "n_nodes": i["n_nodes"],
                  "sheave_elements": i.get("sheave", {}).get("n_elements", 0),
                  "element_size_m": i["element_size_m"]["wire_m"],
                  "elements_per_diameter": case["mesh"]["elements_per_diameter"],
                  "min_sicn": i["quality"]["min_sicn"], "mean_sicn": i["quality"]["mean_sicn"],
                  "max_volume_rel_error": i["max_volume_rel_error"],
                  "max_volume_p2_rel_error": i["quadratic_geometry"]["max_volume_rel_error"],
                  "time_phases_s": i["time_phases_s"],
                  "max_cad_volume_rel_error": i["max_cad_volume_rel_error"],
                  "min_clearance_m": i["min_clearance_m"]}))
"""


def _one(case: str, factor: float) -> dict:
    env = dict(os.environ, OMP_NUM_THREADS="1", ROPEFEM_QUIET="1")
    with tempfile.TemporaryDirectory() as cache:
        res = subprocess.run(
            [sys.executable, "-c", _CHILD, str(ROOT / "cases" / f"{case}.toml"), str(factor), cache],
            capture_output=True,
            text=True,
            env=env,
            cwd=ROOT,
            timeout=1800,
        )
    if res.returncode != 0:
        return {"error": res.stderr.strip().splitlines()[-1] if res.stderr.strip() else f"exit {res.returncode}"}
    return json.loads(res.stdout.strip().splitlines()[-1])


def run(out_dir: Path, cases: tuple[str, ...] = CASES) -> dict:
    out_dir = Path(out_dir)
    rows = []
    for case in cases:
        for label, factor in (("default", 1.0), ("fine", FINE_FACTOR)):
            r = _one(case, factor)
            r.update(case=case, size=label)
            rows.append(r)
            print(
                f"  {case} {label}: {r.get('n_elements', '-')} tets, {r.get('wall_s', float('nan')):.1f} s, "
                f"{r.get('peak_rss_MiB', float('nan')):.0f} MiB",
                flush=True,
            )
    lines = [
        "# Meshing time and peak memory (gmsh HXT, 1 thread; shared, loaded 2-core machine)",
        "",
        "| case | size | el/diameter | h (mm) | tets | sheave tets | nodes | wall (s) | peak RSS (MiB) "
        "| tet generation (s) | min SICN | mean SICN | max wire vol. error, linear / curved | min clearance (um) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['case']} | {r['size']} | failed: {r['error']} |")
            continue
        lines.append(
            f"| {r['case']} | {r['size']} | {r['elements_per_diameter']:g} | {r['element_size_m'] * 1e3:.3f} "
            f"| {r['n_elements']} | {r['sheave_elements']} | {r['n_nodes']} | {r['wall_s']:.1f} "
            f"| {r['peak_rss_MiB']:.0f} | {r['time_phases_s']['tetrahedra']:.1f} | {r['min_sicn']:.3f} "
            f"| {r['mean_sicn']:.3f} | {r['max_volume_rel_error'] * 100:.2f} % / "
            f"{r['max_volume_p2_rel_error'] * 100:.3f} % | {r['min_clearance_m'] * 1e6:.1f} |"
        )
    write_text(out_dir / "mesh_bench.md", "\n".join(lines) + "\n")
    write_json(out_dir / "mesh_bench.json", {"rows": rows})
    target = next((r for r in rows if r["case"] == "1x36" and r["size"] == "default" and "error" not in r), None)
    summary = {"rows": rows}
    if target:
        summary["target_1x36_default"] = {
            "wall_s": target["wall_s"],
            "peak_rss_MiB": target["peak_rss_MiB"],
            "meets_90s_4GiB": target["wall_s"] <= 90 and target["peak_rss_MiB"] <= 4096,
        }
    return summary


if __name__ == "__main__":
    print(json.dumps(run(Path(sys.argv[1] if len(sys.argv) > 1 else "results/bench")), indent=1))
