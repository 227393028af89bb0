"""``make verify``: run every ``bench/verify_*.py`` study (mesh convergence etc.).

Each module provides ``run(out_dir: pathlib.Path) -> dict`` and writes its own tables;
the dicts are gathered into ``<out>/verify.json``.
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import time
from pathlib import Path

import bench
from ropefem.io import write_json


def main() -> None:
    ap = argparse.ArgumentParser(prog="python -m bench.verify")
    ap.add_argument("--out", default="results/verify")
    ap.add_argument("--only", action="append", default=[])
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = sorted(m.name for m in pkgutil.iter_modules(bench.__path__) if m.name.startswith("verify_"))
    if args.only:
        names = [n for n in names if n.removeprefix("verify_") in args.only]
    summary = {}
    for name in names:
        t0 = time.perf_counter()
        print(f"== {name}", flush=True)
        res = importlib.import_module(f"bench.{name}").run(out)
        res["wall_s"] = round(time.perf_counter() - t0, 2)
        summary[name] = res
        write_json(out / "verify.json", summary)
    print(f"wrote {out / 'verify.json'}")


if __name__ == "__main__":
    main()
