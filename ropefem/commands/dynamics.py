"""``ropefem dynamics CASE.toml --out DIR``: one duty cycle of the dragline front end.

Writes ``loads.csv`` (the LoadHistory), ``dynamics.json`` (peaks with times, limits, flags) and
``loads.png``.  The machine case is validated before anything is written.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from . import add_output_arguments

DYNAMICS_WRITES = ("loads.csv", "dynamics.json", "loads.png")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("case", help="machine case TOML (e.g. cases/marion7800.toml)")
    add_output_arguments(p)
    p.add_argument("--quiet", action="store_true", help="no progress output")


def run(args: argparse.Namespace) -> int:
    from ropefem.cache import default_cache_dir
    from ropefem.case import load_machine_case
    from ropefem.folders import check_apart, claim_output, output_folder
    from ropefem.progress import set_quiet, status

    if args.quiet:
        set_quiet(True)
    case = load_machine_case(args.case)  # CaseError -> exit code 2, nothing written
    claim = claim_output(args.out, "dynamics", overwrite=args.overwrite, writes=DYNAMICS_WRITES)
    check_apart(claim.path, Path(default_cache_dir()))
    from dynamics import simulate
    from dynamics.results import write_outputs

    h = simulate(case, progress=not args.quiet)
    with output_folder(claim, case=case.get("name", "")) as tmp:
        s = write_outputs(h, tmp)
    pk = s["peaks"]
    status(
        f"peak drag {pk['drag_tension_N']['value'] / 1e3:.1f} kN at {pk['drag_tension_N']['t_s']:.2f} s, "
        f"peak hoist {pk['hoist_tension_N']['value'] / 1e3:.1f} kN at {pk['hoist_tension_N']['t_s']:.2f} s, "
        f"peak swing torque {abs(pk['swing_torque_Nm']['value']) / 1e6:.2f} MN m"
    )
    for f in s["flags"]:
        status(f"FLAG: {f}")
    status(f"wrote {args.out}/loads.csv, dynamics.json, loads.png")
    return 0
