"""``ropefem batch BATCH.toml``: parameter sweeps on dask.distributed, resumable.

Every expanded case is validated first (one line, exit 2, nothing written).  Exit 0 when
every case finished, 1 when some failed after their retries (listed, and in the manifest),
3 when a stage is missing from this build.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import add_output_arguments


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("batch", help="batch file (TOML): base_case + [sweep]")
    add_output_arguments(p, required=False, default="results/batch-<name>")
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:PORT",
        help="use this running dask scheduler instead of an embedded local cluster",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=2,
        help="local worker processes, one thread each (default 2; 0 = serial, no dask)",
    )
    p.add_argument("--dashboard", action="store_true", help="serve the dask dashboard on :8787")
    p.add_argument("--cache", default=None, help="artifact cache folder (default $ROPEFEM_CACHE or .ropefem-cache)")
    p.add_argument("--quiet", action="store_true", help="no progress bars (also ROPEFEM_QUIET=1)")


def run(args: argparse.Namespace) -> int:
    from ..batch import load_batch, run_batch
    from ..pipeline import StageUnavailable
    from ..progress import set_quiet
    from ..schema import CaseError

    if args.quiet:
        set_quiet(True)
    if args.workers < 0:
        raise CaseError("--workers", args.workers, ">= 0", "out of range")
    if args.scheduler is not None and not args.scheduler.startswith(("tcp://", "tls://", "inproc://", "ucx://")):
        raise CaseError("--scheduler", args.scheduler, "an address such as tcp://HOST:PORT", "malformed address")
    batch = load_batch(args.batch)
    out = Path(args.out) if args.out else Path("results") / f"batch-{batch.name}"
    try:
        res = run_batch(
            batch,
            out,
            scheduler=args.scheduler,
            workers=args.workers,
            dashboard=args.dashboard,
            cache_dir=args.cache,
            overwrite=args.overwrite,
        )
    except StageUnavailable as exc:
        print(f"ropefem batch: {exc}", file=sys.stderr)
        return 3
    counts = {s: sum(1 for v in res.status.values() if v == s) for s in ("done", "failed", "pending")}
    print(
        f"batch {batch.name}: {counts['done']} done ({len(res.ran)} run now, {len(res.skipped)} finished before), "
        f"{counts['failed']} failed, {counts['pending']} pending; {res.wall_s:.1f} s"
    )
    for cid, msg in sorted(res.failed.items()):
        print(f"  failed {cid}: {msg}")
    print(f"summary: {res.summary_csv}" + (f"; plots: {', '.join(str(p) for p in res.plots)}" if res.plots else ""))
    return 0 if counts["failed"] == 0 and counts["pending"] == 0 else 1
