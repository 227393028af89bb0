"""``ropefem mesh CASE.toml --out DIR``: build and mesh a strand (straight or over a sheave)."""

from __future__ import annotations

import argparse
from pathlib import Path

from . import add_output_arguments

MESH_WRITES = ("mesh.msh", "mesh.vtu", "mesh_p2.npz", "mesh.json")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("case", help="strand case file (TOML)")
    add_output_arguments(p)
    p.add_argument("--cache", default=None, help="cache folder (default: $ROPEFEM_CACHE or .ropefem-cache)")
    p.add_argument("--quiet", action="store_true", help="no progress output")


def run(args: argparse.Namespace) -> int:
    from ..cache import default_cache_dir
    from ..case import load_case
    from ..folders import check_apart, claim_output, output_folder
    from ..progress import set_quiet

    if args.quiet:
        set_quiet(True)
    case = load_case(args.case)  # validates everything (exit 2) before any output
    claim = claim_output(args.out, "mesh", overwrite=args.overwrite, writes=MESH_WRITES)
    check_apart(claim.path, Path(args.cache or default_cache_dir()))
    from geometry import build_mesh

    mesh = build_mesh(case, cache_dir=Path(args.cache) if args.cache else None, progress=not args.quiet)
    out = Path(args.out)
    with output_folder(claim, case=case["name"]) as tmp:
        mesh.write(tmp)
    i = mesh.info
    vol = i["max_volume_rel_error"] * 100
    vol2 = i["quadratic_geometry"]["max_volume_rel_error"] * 100
    cad = i["max_cad_volume_rel_error"] * 100
    gap = "n/a" if i["min_clearance_m"] is None else f"{i['min_clearance_m'] * 1e6:.2f} um"
    print(
        f"{i['case']}: {i['n_wires']} wires{' + sheave' if 'sheave' in i else ''}, "
        f"{i['n_elements']} tets, {i['n_nodes']} nodes, SICN min {i['quality']['min_sicn']:.3f} "
        f"mean {i['quality']['mean_sicn']:.3f}"
    )
    print(
        f"  min in-layer clearance {gap}; largest wire volume error: linear mesh {vol:.2f} %, "
        f"curved (order=2) mesh {vol2:.3f} %, CAD {cad:.1e} %; {i['time_s']:.1f} s"
    )
    print(f"  wrote {out / 'mesh.msh'}, {out / 'mesh.vtu'}, {out / 'mesh_p2.npz'}, {out / 'mesh.json'}")
    return 0
