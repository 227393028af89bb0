"""``ropefem run CASE.toml --out DIR``: the whole pipeline for one case, with a report.

Validates everything first (case file, machine case, load similitude): on invalid input it
prints one line and exits with 2, leaving no output folder.  A stage missing from this build
stops the run with exit code 3 and a message naming it; a stage that fails while running
(e.g. a diverging solve) gives exit code 1, one line naming the stage, and no output folder.
The output folder must be new, empty or written by ropefem (``--overwrite``: also beside other
files, which are kept); see :mod:`ropefem.folders`.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from . import add_output_arguments


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("case", help="strand case file (TOML)")
    add_output_arguments(p, required=False, default="results/<case name>")
    p.add_argument("--quiet", action="store_true", help="no progress bars or status lines (also ROPEFEM_QUIET=1)")
    p.add_argument("--cache", default=None, help="artifact cache folder (default $ROPEFEM_CACHE or .ropefem-cache)")
    p.add_argument("--no-render", action="store_true", help="skip the PNG renders")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a case key, e.g. --set fatigue.n_load_levels=3 --set solver.order=1 (repeatable)",
    )
    p.add_argument(
        "--stages",
        choices=("full", "solve"),
        default="full",
        help="full pipeline (default) or mesh + one solve at load.axial_force_N",
    )


def run(args: argparse.Namespace) -> int:
    from .. import pipeline
    from ..batch import load_case_with
    from ..cache import default_cache_dir
    from ..folders import check_apart, claim_output
    from ..progress import quiet, set_quiet
    from ..report import summary_table

    if args.quiet:
        set_quiet(True)
    case = load_case_with(args.case, args.set)
    out = Path(args.out) if args.out else Path("results") / case["name"]
    claim = claim_output(out, "run", overwrite=args.overwrite, writes=pipeline.RUN_WRITES)  # before any work
    check_apart(claim.path, Path(args.cache or default_cache_dir()))
    try:
        prep = pipeline.prepare(case, args.stages, args.cache, progress=not quiet())
        res = pipeline.run_case(
            case,
            claim,
            stages=args.stages,
            cache_dir=args.cache,
            render=not args.no_render,
            progress=not quiet(),
            prepared=prep,
        )
    except pipeline.StageUnavailable as exc:
        print(f"ropefem run: {exc}", file=sys.stderr)
        return 3
    except pipeline.StageFailed as exc:
        if os.environ.get("ROPEFEM_DEBUG", "") not in ("", "0"):
            raise
        print(f"ropefem run: {exc} (no output written; ROPEFEM_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 1
    print(summary_table(res.results, yield_Pa=case["material"]["yield_strength_Pa"]))
    print(f"\nreport: {out / 'report.md'} (and report.html); results: {out / 'results.json'}")
    return 0
