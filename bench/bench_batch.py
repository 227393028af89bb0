"""Batch throughput: 8 load cases on 2 local dask workers against the same 8 cases run serially.

Target: speed-up >= 1.8x on the 2-core machine.

Both runs are the command a user types, ``python -m ropefem batch FILE --workers N``, in a fresh
subprocess from an empty cache, so the wall times include Python start-up, the imports, the
load-history and mesh build, the cluster start (parallel) and the summary.  The serial run
(``--workers 0``) gets the same environment as the dask workers (:func:`ropefem.batch.worker_environ`:
one BLAS thread, glibc malloc on transparent huge pages), so the ratio measures the parallel
run alone; ``serial_default_env`` repeats it with the environment unchanged (what
``--workers 0`` gives without those settings) to show what the malloc setting is worth.

The 2-core machine is shared, so besides the wall time each run records CPU seconds:

* ``total_cpu_s``: every process of the run (``RUSAGE_CHILDREN``: the client, the scheduler
  thread, the nannies and the worker processes, which are waited for);
* ``cases``: per case CPU (user + system), minor page faults, context switches, stage times,
  the process that ran it (from ``manifest.jsonl``);
* ``overhead_cpu_s`` = total - sum of cases: start-up, imports, mesh, cluster, summary;
* ``idle_core_s`` = 2 x wall - total CPU: core time the run did not use (on a shared machine
  this includes the time other work took);
* per worker: cases run, CPU, first start and last end relative to the batch start;
* ``machine``: load average and the whole machine's busy / idle / steal seconds from
  ``/proc/stat`` during the run, so the share taken by other work is visible.

``speedup`` is the wall-clock ratio of the first serial and parallel runs;
``ROPEFEM_BENCH_REPEAT=n`` runs the pair n times, alternating serial and parallel, and reports
the ratio of every two neighbouring runs (``adjacent_pairs``) and their median, because the
shared host's speed drifts between runs; ``cpu_speedup_bound`` = serial CPU / (parallel CPU / 2) is
what the parallel run would give if no core idled and nothing else ran.

Batches (``ROPEFEM_BENCH_BATCH``, comma separated, default ``small``):

* ``small``: the seed's straight 1x6 strand, 40 mm long, P1, 5 elements per wire diameter,
  10-80 kN: 22,770 DOFs, 8 Newton steps, ~6 CPU s per case (the batch of the earlier
  measurements; fixed costs are a large share of it);
* ``long``: the same strand 80 mm long (about twice the DOFs, ~18-21 CPU s per case), closer to
  a real load case where the fixed costs are a small share; adds ~6 min;
* ``seed``: ``cases/1x6.toml`` as shipped (P2, 4.5 elements per wire diameter, 0.2 m: the
  seed strand at the mesh a user gets), 60-130 s per case; adds ~17 min per serial/parallel pair.

``ROPEFEM_BENCH_CASE_1X36=1`` also times ``ropefem run cases/1x36.toml`` (what ``make
case-1x36`` runs) with its peak memory; that takes minutes, so it is opt-in.
"""

from __future__ import annotations

import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent

#: the swept loads (N) of the 1x6 strand: 10..80 kN (below the ~100 kN breaking force of the seed strand)
FORCES_N = [10e3, 20e3, 30e3, 40e3, 50e3, 60e3, 70e3, 80e3]

#: name -> fixed sweep keys of the benchmark batch (see the module docstring)
BATCHES: dict[str, dict[str, Any]] = {
    "small": {"solver.order": 1, "mesh.elements_per_diameter": 5.0, "placement.length_m": 0.04},
    "long": {"solver.order": 1, "mesh.elements_per_diameter": 5.0, "placement.length_m": 0.08},
    "seed": {},
}
WORKERS = 2


def _batch_file(folder: Path, kind: str = "small") -> Path:
    path = folder / f"bench-batch-{kind}.toml"
    fixed = "".join(f'"{k}" = [{v}]\n' for k, v in BATCHES[kind].items())
    path.write_text(
        f'name = "bench-{kind}"\n'
        f'base_case = "{ROOT / "cases" / "1x6.toml"}"\n'
        'stages = "solve"\n'
        "[sweep]\n"
        f'"load.axial_force_N" = {FORCES_N}\n' + fixed
    )
    return path


def _proc_stat() -> dict[str, float]:
    """Whole-machine CPU seconds since boot: busy, idle (+ iowait), steal."""
    try:
        vals = [float(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    except (OSError, ValueError):
        return {}
    hz = os.sysconf("SC_CLK_TCK")
    user, nice, system, idle, iowait, irq, softirq, steal = (vals + [0.0] * 8)[:8]
    return {
        "busy_s": (user + nice + system + irq + softirq) / hz,
        "idle_s": (idle + iowait) / hz,
        "steal_s": steal / hz,
    }


def _children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _timed_batch(batch_path: Path, out: Path, cache: Path, workers: int, env: dict[str, str]) -> dict:
    """Run ``ropefem batch`` in a subprocess; wall, CPU of all its processes, per-case accounting."""
    from ropefem.batch import load_batch, read_manifest

    cmd = [
        sys.executable,
        "-m",
        "ropefem",
        "batch",
        str(batch_path),
        "--out",
        str(out),
        "--cache",
        str(cache),
        "--workers",
        str(workers),
        "--quiet",
    ]
    load0, stat0, cpu0 = os.getloadavg(), _proc_stat(), _children_cpu()
    t0 = time.time()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.time() - t0
    cpu, stat1, load1 = _children_cpu() - cpu0, _proc_stat(), os.getloadavg()
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr[-2000:]}")
    batch = load_batch(batch_path)
    done = {r["id"]: r for r in read_manifest(out) if r.get("event") == "done" and not r.get("skipped")}
    missing = [cid for cid in batch.ids if cid not in done]
    if missing:
        raise RuntimeError(f"bench batch cases not done: {missing}")
    cases = []
    for cid, params in zip(batch.ids, batch.params):
        r = done[cid]
        u = r.get("usage") or {}
        cases.append(
            {
                "axial_force_N": params["load.axial_force_N"],
                "pid": r.get("pid"),
                "wall_s": round(r["time_s"], 2),
                "cpu_s": round(r["cpu_s"], 2),
                "user_s": u.get("user_s"),
                "sys_s": u.get("sys_s"),
                "minor_faults": u.get("minor_faults"),
                "invol_switches": u.get("invol_switches"),
                "vol_switches": u.get("vol_switches"),
                "start_s": round(r["t_start"] - t0, 2),
                "end_s": round(r["t_end"] - t0, 2),
                "stage_s": r.get("stage_s"),
            }
        )
    per_pid: dict[Any, dict[str, Any]] = {}
    for c in sorted(cases, key=lambda c: c["start_s"]):
        w = per_pid.setdefault(
            c["pid"], {"n_cases": 0, "cpu_s": 0.0, "busy_wall_s": 0.0, "first_start_s": c["start_s"], "last_end_s": 0.0}
        )
        w["n_cases"] += 1
        w["cpu_s"] = round(w["cpu_s"] + c["cpu_s"], 2)
        w["busy_wall_s"] = round(w["busy_wall_s"] + c["wall_s"], 2)
        w["last_end_s"] = max(w["last_end_s"], c["end_s"])
    case_cpu = sum(c["cpu_s"] for c in cases)
    machine = {"loadavg_1min_before_after": [round(load0[0], 2), round(load1[0], 2)]}
    if stat0 and stat1:
        machine.update({k: round(stat1[k] - stat0[k], 1) for k in stat0})
        machine["other_work_cpu_s"] = round(max(machine["busy_s"] - cpu, 0.0), 1)
    return {
        "command": " ".join(["python"] + cmd[1:]),
        "workers": workers,
        "wall_s": round(wall, 2),
        "total_cpu_s": round(cpu, 2),
        "case_cpu_s": round(case_cpu, 2),
        "overhead_cpu_s": round(cpu - case_cpu, 2),
        "idle_core_s": round(os.cpu_count() * wall - cpu, 1) if os.cpu_count() else None,
        "mean_case_cpu_s": round(case_cpu / len(cases), 3),
        "processes": per_pid,
        "cases": cases,
        "machine": machine,
    }


def _warm_up(work: Path, env: dict[str, str]) -> dict:
    """One tiny solve first, so numba's on-disk kernel cache is filled before either timed run
    (a cold cache costs every fresh process several CPU seconds of compilation)."""
    tiny = ROOT / "tests" / "data" / "pipeline" / "tiny.toml"
    if not tiny.is_file():
        return {"skipped": f"{tiny} not found"}
    cmd = [
        sys.executable,
        "-m",
        "ropefem",
        "run",
        str(tiny),
        "--stages",
        "solve",
        "--quiet",
        "--out",
        str(work / "warm-up"),
        "--cache",
        str(work / "cache-warm-up"),
    ]
    t0 = time.time()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    return {"command": " ".join(["python"] + cmd[1:]), "rc": proc.returncode, "wall_s": round(time.time() - t0, 2)}


def bench_speedup(out_dir: Path, kind: str = "small", default_env_serial: bool = True) -> dict:
    from ropefem.batch import load_batch, worker_environ
    from ropefem.pipeline import StageUnavailable, check_stages

    work = out_dir / f"bench_batch-{kind}"
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    batch_path = _batch_file(work, kind)
    try:
        check_stages(load_batch(batch_path).cases[0], "solve")
    except StageUnavailable as exc:
        return {"skipped": str(exc)}
    base = {k: v for k, v in os.environ.items() if k not in ("ROPEFEM_STAGES",)}
    base["ROPEFEM_QUIET"] = "1"
    same = dict(base, **worker_environ(base))  # what the workers get, for the serial run too
    warm = _warm_up(work, same)
    runs = {
        "serial": _timed_batch(batch_path, work / "serial", work / "cache-serial", 0, same),
        "parallel": _timed_batch(batch_path, work / "parallel", work / "cache-parallel", WORKERS, same),
    }
    # the host's speed drifts by 15-20 % over minutes (measured: the same serial batch took
    # 717 s and 609 s twenty minutes apart), so repeats alternate serial and parallel and every
    # pair of neighbouring runs gives a ratio
    sequence = [("serial", runs["serial"]), ("parallel", runs["parallel"])]
    for rep in range(1, max(1, int(os.environ.get("ROPEFEM_BENCH_REPEAT", "1") or 1))):
        for name, workers in (("serial", 0), ("parallel", WORKERS)):
            sequence.append(
                (name, _timed_batch(batch_path, work / f"{name}-{rep}", work / f"cache-{name}-{rep}", workers, same))
            )
    walls = [(name, r["wall_s"], r["case_cpu_s"]) for name, r in sequence]
    pairs = []
    for (n1, w1, c1), (n2, w2, c2) in zip(walls, walls[1:]):
        (ws, cs), (wp, cp) = ((w1, c1), (w2, c2)) if n1 == "serial" else ((w2, c2), (w1, c1))
        pairs.append({"speedup": round(ws / wp, 3), "case_cpu_ratio_parallel_over_serial": round(cp / cs, 3)})
    if default_env_serial:
        runs["serial_default_env"] = _timed_batch(
            batch_path, work / "serial-default", work / "cache-serial-default", 0, base
        )
    ser, par = runs["serial"], runs["parallel"]
    identical = all(
        (work / "serial" / "cases" / p.name / "results.json").read_bytes() == (p / "results.json").read_bytes()
        for p in (work / "parallel" / "cases").iterdir()
        if not p.name.startswith(".")
    )
    busiest = max(w["cpu_s"] for w in par["processes"].values())
    return {
        "batch": kind,
        "sweep": {"load.axial_force_N": FORCES_N, **BATCHES[kind]},
        "n_cases": len(FORCES_N),
        "workers": WORKERS,
        "environment": {k: v for k, v in same.items() if k in worker_environ(base)},
        **runs,
        "speedup": round(ser["wall_s"] / par["wall_s"], 3),
        "target_speedup": 1.8,
        # with no idle core and no other work, a 2-worker run takes its CPU / 2
        "cpu_speedup_bound": round(ser["total_cpu_s"] / (par["total_cpu_s"] / WORKERS), 3),
        "busiest_worker_case_cpu_s": busiest,
        "case_cpu_ratio_parallel_over_serial": round(par["case_cpu_s"] / ser["case_cpu_s"], 3),
        "results_identical_serial_vs_parallel": identical,
        "warm_up": warm,
        "run_walls_s": [[name, w] for name, w, _ in walls],
        "adjacent_pairs": pairs,
        "speedup_median": round(statistics.median(p["speedup"] for p in pairs), 3),
        "note": "wall times depend on other work on the machine: see machine.other_work_cpu_s and loadavg",
    }


def bench_case_1x36(out_dir: Path) -> dict:
    out = out_dir / "case-1x36"
    cache = out_dir / "cache-1x36"
    shutil.rmtree(out, ignore_errors=True)
    cmd = [
        sys.executable,
        "-m",
        "ropefem",
        "run",
        str(ROOT / "cases" / "1x36.toml"),
        "--out",
        str(out),
        "--quiet",
        "--cache",
        str(cache),
    ]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    peak_kib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return {
        "command": " ".join(cmd[2:]),
        "rc": proc.returncode,
        "wall_s": round(wall, 1),
        "peak_rss_GiB": round(peak_kib / 2**20, 2),
        "target_wall_s": 600,
        "target_peak_GiB": 12,
        "stderr_tail": proc.stderr[-2000:] if proc.returncode else "",
    }


def _summary_line(kind: str, r: dict) -> str:
    if "skipped" in r:
        return f"batch {kind}: skipped ({r['skipped']})"
    s, p = r["serial"], r["parallel"]
    return (
        f"batch {kind}: serial {s['wall_s']:.1f} s wall / {s['total_cpu_s']:.1f} CPU s, "
        f"2 workers {p['wall_s']:.1f} s wall / {p['total_cpu_s']:.1f} CPU s: speed-up {r['speedup']:.2f}x "
        f"(CPU bound {r['cpu_speedup_bound']:.2f}x; case CPU x{r['case_cpu_ratio_parallel_over_serial']:.2f} "
        f"in workers; other work on the machine {p['machine'].get('other_work_cpu_s')} CPU s)"
        + (
            f"; neighbouring pairs {[q['speedup'] for q in r['adjacent_pairs']]}, median {r['speedup_median']}x"
            if len(r.get("adjacent_pairs", [])) > 1
            else ""
        )
    )


def run(out_dir: Path) -> dict:
    from ropefem.io import write_json

    out_dir = Path(out_dir)
    kinds = [k.strip() for k in os.environ.get("ROPEFEM_BENCH_BATCH", "small").split(",") if k.strip()]
    unknown = [k for k in kinds if k not in BATCHES]
    if unknown:
        raise SystemExit(f"ROPEFEM_BENCH_BATCH: unknown batch {unknown}; choose from {sorted(BATCHES)}")
    res: dict[str, Any] = {}
    for i, kind in enumerate(kinds):
        res[f"speedup_8_cases_2_workers_{kind}"] = r = bench_speedup(
            out_dir, kind, default_env_serial=i == 0 and kind == "small"
        )
        print(_summary_line(kind, r), file=sys.stderr, flush=True)
    if os.environ.get("ROPEFEM_BENCH_CASE_1X36", "") not in ("", "0"):
        res["case_1x36"] = bench_case_1x36(out_dir)
    write_json(out_dir / "bench_batch.json", res)
    return res


if __name__ == "__main__":
    print(json.dumps(run(Path(sys.argv[1] if len(sys.argv) > 1 else "results/bench")), indent=2))
