"""``make bench``: run every ``bench/bench_*.py`` and write their figures to ``--out``.

Each module provides ``run(out_dir: pathlib.Path) -> dict``; the dicts are gathered into
``<out>/bench.json`` and each module may also write its own tables/plots.
``--only NAME`` runs a subset (e.g. ``--only mesh``).
"""
from __future__ import annotations

import argparse
import importlib
import json
import pkgutil
import platform
import time
from pathlib import Path

import bench
from ropefem.io import write_json


def main() -> None:
    ap = argparse.ArgumentParser(prog="python -m bench")
    ap.add_argument("--out", default="results/bench")
    ap.add_argument("--only", action="append", default=[])
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = sorted(m.name for m in pkgutil.iter_modules(bench.__path__) if m.name.startswith("bench_"))
    if args.only:
        names = [n for n in names if n.removeprefix("bench_") in args.only]
    summary = {"machine": {"python": platform.python_version(), "cpu": platform.processor(),
                           "node": platform.machine()}, "results": {}}
    path = out / "bench.json"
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


if __name__ == "__main__":
    main()
