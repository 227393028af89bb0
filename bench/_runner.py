"""Shared driver of ``make bench`` and ``make verify``: run ``bench/<prefix>*.py`` modules."""

from __future__ import annotations

import argparse
import importlib
import json
import pkgutil
import time
from pathlib import Path
from typing import Any

import bench
from ropefem.io import write_json


def run_modules(
    prefix: str, prog: str, default_out: str, summary_name: str, header: dict[str, Any] | None = None
) -> None:
    """Run every ``bench/<prefix>*.py`` (``run(out_dir) -> dict``); gather into ``<out>/<summary_name>``.

    Results of modules not run this time are kept from the previous summary, so
    ``--only NAME`` refreshes one entry.
    """
    ap = argparse.ArgumentParser(prog=prog)
    ap.add_argument("--out", default=default_out)
    ap.add_argument("--only", action="append", default=[], help="module name without the prefix (repeatable)")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = sorted(m.name for m in pkgutil.iter_modules(bench.__path__) if m.name.startswith(prefix))
    if args.only:
        names = [n for n in names if n.removeprefix(prefix) in args.only]
    path = out / summary_name
    summary = {**(header or {}), "results": {}}
    if path.exists():
        summary["results"] = json.loads(path.read_text()).get("results", {})
    for name in names:
        t0 = time.perf_counter()
        print(f"== {name}", flush=True)
        res = importlib.import_module(f"bench.{name}").run(out)
        res["wall_s"] = round(time.perf_counter() - t0, 2)
        summary["results"][name] = res
        write_json(path, summary)
    print(f"wrote {path}")
