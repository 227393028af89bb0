"""Benchmark: one full ~60 s duty cycle of the Marion 7800 front end, equations cached.

Target: <= 2 s per cycle once the equations are generated.  Writes the cycle's
loads.csv / dynamics.json / loads.png under ``<out>/dynamics`` and returns the timings.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

CASE = Path(__file__).resolve().parents[1] / "cases" / "marion7800.toml"


def run(out_dir: Path) -> dict:
    os.environ.setdefault("ROPEFEM_QUIET", "1")
    from dynamics import codegen, simulate
    from dynamics.results import write_outputs
    from ropefem.case import load_machine_case

    case = load_machine_case(CASE)
    t0 = time.perf_counter()
    codegen.load_functions()  # generate once (or load from the cache)
    t_load = time.perf_counter() - t0
    walls, cpus = [], []
    h = None
    for _ in range(3):
        t0, c0 = time.perf_counter(), time.process_time()
        h = simulate(case, progress=False)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)  # CPU time: the wall time on an idle core
    s = write_outputs(h, Path(out_dir) / "dynamics")
    return {
        "equations_load_or_generate_s": round(t_load, 3),
        "cycle_wall_s_min": round(min(walls), 3),
        "cycle_wall_s_all": [round(w, 3) for w in walls],
        "cycle_cpu_s_min": round(min(cpus), 3),
        "target_s": 2.0,
        "samples": s["samples"],
        "peak_drag_N": s["peaks"]["drag_tension_N"]["value"],
        "peak_hoist_N": s["peaks"]["hoist_tension_N"]["value"],
        "max_constraint_residual_m": s["max_constraint_residual_m"],
        "energy_balance_rel_error": s["energy"]["balance_rel_error"],
        "cpu_count": os.cpu_count(),
        "load_average": os.getloadavg()[0],
    }
