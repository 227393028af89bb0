"""``ropefem solve CASE.toml --out DIR``: mesh (cached) + contact FE solve -> solution.vtu, results.json."""

from __future__ import annotations

import argparse
from pathlib import Path

from . import add_output_arguments


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("case", help="strand case file (TOML)")
    add_output_arguments(p)
    p.add_argument("--force", type=float, default=None, help="axial force (N), overrides [load].axial_force_N")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument("--no-vtu", action="store_true", help="skip the VTU files (results.json only)")


def run(args: argparse.Namespace) -> int:
    from ropefem.cache import default_cache_dir
    from ropefem.case import load_case
    from ropefem.fem.spec import require_load
    from ropefem.folders import check_apart, claim_output, output_folder
    from ropefem.progress import set_quiet, status
    from ropefem.schema import CaseError
    from ropefem.solution_io import SOLUTION_FILES

    if args.quiet:
        set_quiet(True)
    case = load_case(args.case)  # validate before any output
    if args.force is not None and not 0.0 <= args.force <= 1e8:
        raise CaseError("--force", args.force, ">= 0 and <= 1e8 (N)", "out of range")
    require_load(case["load"], args.force, also="--force")
    claim = claim_output(args.out, "solve", overwrite=args.overwrite, writes=SOLUTION_FILES)
    check_apart(claim.path, Path(default_cache_dir()))
    from geometry import build_mesh
    from ropefem.fem import NewtonError, solve_case
    from ropefem.fem.solvers import SolverError
    from ropefem.solution_io import write_solution

    mesh = build_mesh(case, progress=not args.quiet)
    try:
        sol = solve_case(case, mesh, axial_force_N=args.force, progress=not args.quiet)
    except (NewtonError, SolverError) as exc:
        import sys

        print(f"error: {exc}", file=sys.stderr)
        return 1
    out = Path(args.out)
    with output_folder(claim, case=case["name"]) as tmp:
        write_solution(sol, tmp, vtu=not args.no_vtu)
    status(f"solve: wrote {out}/results.json")
    return 0
