"""Batch throughput: 8 load cases on 2 local dask workers against a serial in-process loop.

Target (issue 6): speed-up >= 1.8x on the 2-core machine.  Both runs start from an empty cache,
so each meshes the strand once (the parallel run meshes under the pipeline's file lock while
the other worker waits); the parallel time includes starting the local cluster and the
workers' imports.  The case is the seed's straight 1x6 strand, 40 mm long, P1, 5 elements per
wire diameter (one FE solve ~ 10 CPU s): big enough that the fixed costs are a modest
share, small enough to run on the shared machine.  Figures go to ``<out>/bench_batch.json``, with the CPU seconds of every case and the
load average, because the 2-core machine is shared and wall times depend on other work.

``ROPEFEM_BENCH_CASE_1X36=1`` also times ``ropefem run cases/1x36.toml`` (what ``make
case-1x36`` runs) with its peak memory; that takes minutes, so it is opt-in.
"""
from __future__ import annotations

import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: the swept loads (N) of the 1x6 strand: 10..80 kN (below the ~100 kN breaking force of the seed strand)
FORCES_N = [10e3, 20e3, 30e3, 40e3, 50e3, 60e3, 70e3, 80e3]


def _batch_file(folder: Path) -> Path:
    path = folder / "bench-batch.toml"
    path.write_text(
        'name = "bench"\n'
        f'base_case = "{ROOT / "cases" / "1x6.toml"}"\n'
        'stages = "solve"\n'
        "[sweep]\n"
        f'"load.axial_force_N" = {FORCES_N}\n'
        '"solver.order" = [1]\n'
        '"mesh.elements_per_diameter" = [5.0]\n'
        '"placement.length_m" = [0.04]\n')
    return path


def _timed_batch(batch_path: Path, out: Path, cache: Path, workers: int) -> dict:
    """Wall time of the batch, the load average around it and the CPU seconds of its cases."""
    from ropefem.batch import load_batch, read_manifest, run_batch

    batch = load_batch(batch_path)
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    res = run_batch(batch, out, workers=workers, cache_dir=cache, progress=False)
    wall = time.perf_counter() - t0
    bad = {k: v for k, v in res.status.items() if v != "done"}
    if bad:
        raise RuntimeError(f"bench batch cases not done: {bad}; failures {res.failed}")
    done = [r for r in read_manifest(out) if r["event"] == "done"]
    per_pid: dict = {}
    for r in done:
        per_pid[r.get("pid")] = per_pid.get(r.get("pid"), 0.0) + (r.get("cpu_s") or 0.0)
    return {"wall_s": round(wall, 2), "case_wall_s": [round(r["time_s"], 2) for r in done],
            "case_cpu_s": [round(r.get("cpu_s") or 0.0, 2) for r in done],
            "busiest_process_cpu_s": round(max(per_pid.values()), 2) if per_pid else None,
            "loadavg_1min_before_after": [round(load0, 2), round(os.getloadavg()[0], 2)]}


def bench_speedup(out_dir: Path) -> dict:
    from ropefem.pipeline import StageUnavailable, check_stages
    from ropefem.batch import load_batch

    work = out_dir / "bench_batch"
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    batch_path = _batch_file(work)
    try:
        check_stages(load_batch(batch_path).cases[0], "solve")
    except StageUnavailable as exc:
        return {"skipped": str(exc)}
    os.environ["ROPEFEM_QUIET"] = "1"
    serial = _timed_batch(batch_path, work / "serial", work / "cache-serial", workers=0)
    parallel = _timed_batch(batch_path, work / "parallel", work / "cache-parallel", workers=2)
    same = all((work / "serial" / "cases" / p.name / "results.json").read_bytes()
               == (p / "results.json").read_bytes() for p in (work / "parallel" / "cases").iterdir())
    serial_cpu = sum(serial["case_cpu_s"])
    return {"n_cases": len(FORCES_N), "workers": 2, "serial": serial, "parallel": parallel,
            "speedup": round(serial["wall_s"] / parallel["wall_s"], 3),
            # without other load the wall time of a 2-worker run is bounded by its busiest worker
            "cpu_speedup_bound": round(serial_cpu / parallel["busiest_process_cpu_s"], 3)
            if parallel["busiest_process_cpu_s"] else None,
            "target_speedup": 1.8, "results_identical_serial_vs_parallel": same,
            "note": "2-core machine shared with other work: wall times are under contention (see loadavg)"}


def bench_case_1x36(out_dir: Path) -> dict:
    out = out_dir / "case-1x36"
    cache = out_dir / "cache-1x36"
    shutil.rmtree(out, ignore_errors=True)
    cmd = [sys.executable, "-m", "ropefem", "run", str(ROOT / "cases" / "1x36.toml"), "--out", str(out), "--quiet",
           "--cache", str(cache)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    peak_kib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return {"command": " ".join(cmd[2:]), "rc": proc.returncode, "wall_s": round(wall, 1),
            "peak_rss_GiB": round(peak_kib / 2 ** 20, 2), "target_wall_s": 600, "target_peak_GiB": 12,
            "stderr_tail": proc.stderr[-2000:] if proc.returncode else ""}


def run(out_dir: Path) -> dict:
    from ropefem.io import write_json

    out_dir = Path(out_dir)
    res = {"speedup_8_cases_2_workers": bench_speedup(out_dir)}
    if os.environ.get("ROPEFEM_BENCH_CASE_1X36", "") not in ("", "0"):
        res["case_1x36"] = bench_case_1x36(out_dir)
    write_json(out_dir / "bench_batch.json", res)
    return res


if __name__ == "__main__":
    import json

    print(json.dumps(run(Path(sys.argv[1] if len(sys.argv) > 1 else "results/bench")), indent=2))
