"""The driver of :mod:`bench.bench_sfepy`: runs every solve as a measured worker process, then
the tables and ``sfepy_hertz.json`` / ``.md``.

Runs in ropefem's venv only; the workers are ``bench/bench_sfepy.py`` run as a script, by this
Python (ropefem) and by the SfePy venv's (SfePy).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

from bench import bench_sfepy
from bench.bench_sfepy import B_TARGET
from ropefem.io import write_json, write_text

__all__ = ["run_comparison", "tables"]

#: the worker script (both venvs)
WORKER = Path(bench_sfepy.__file__).resolve()


def _child(cmd: list[str], json_path: Path, env: dict) -> dict:
    """Run one worker; wall time, and CPU time and peak RSS of that child alone (``os.wait4``)."""
    log_path = json_path.with_suffix(".log")
    json_path.unlink(missing_ok=True)
    t0 = time.perf_counter()
    with open(log_path, "w") as log:
        pr = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
        _, status, ru = os.wait4(pr.pid, 0)
    wall = time.perf_counter() - t0
    code = os.waitstatus_to_exitcode(status)
    if code != 0 or not json_path.exists():
        return {"failed": True, "returncode": code, "log_tail": log_path.read_text()[-1500:]}
    out = json.loads(json_path.read_text())
    out["process_wall_s"] = round(wall, 2)
    out["process_cpu_s"] = round(ru.ru_utime + ru.ru_stime, 2)
    out["peak_rss_MiB"] = round(ru.ru_maxrss / 1024)  # Linux: KiB
    return out


def tables(runs: list[dict]) -> tuple[list[dict], list[str]]:
    """Ratios SfePy / ours and the Markdown tables of the runs (also used to redo the tables
    from a stored ``sfepy_hertz.json``)."""
    ok = [r for r in runs if not r.get("failed")]
    ours = [r for r in ok if r["code"] == "ours"]  # P2 at the first size, P1 at the second
    lines = [
        "Two-cylinder Hertz line contact (R = 10 mm, b = 0.2 mm target, plane strain, one element layer). "
        "Errors vs Hertz at each run's own P'. Wall and CPU seconds of the whole process "
        "(imports, meshing, solve); shared 2-core machine.",
        "",
        "| code | element | linear solver | h contact (um) | DOFs | Newton | P' (N/mm) | b moment | b fit | p0 fit | "
        "p max | Newton solve (s) | process wall (s) | process CPU (s) | peak RSS (MiB) |",
        "|" + "---|" * 15,
    ]
    for r in runs:
        if r.get("failed"):
            lines.append(
                f"| {r['code']} | — | {r['linear_solver_requested']} | {r['h_contact_m'] * 1e6:.1f} | failed: "
                f"{r['log_tail'][-200:]!r} |" + " |" * 10
            )
            continue
        lines.append(
            f"| {r['code']} | {r['element']} | {r['linear_solver']} | {r['h_contact_m'] * 1e6:.2f} | {r['dofs']} | "
            f"{r['newton_iterations']} | {r['P_N_per_m'] / 1e3:.2f} | {100 * r['err_b_moment']:+.2f} % | "
            f"{100 * r['err_b_fit']:+.2f} % | {100 * r['err_p0_fit']:+.2f} % | {100 * r['err_p_max']:+.2f} % | "
            f"{r['timings_s']['newton_s']:.2f} | {r['process_wall_s']:.1f} | {r['process_cpu_s']:.1f} | "
            f"{r['peak_rss_MiB']} |"
        )
    ratios = []
    for o in ours:
        for r in ok:
            if r["code"] == "ours":
                continue
            ratios.append(
                {
                    "ours": f"{o['element']}, h = {o['h_contact_m'] * 1e6:.2f} um",
                    "sfepy_h_m": r["h_contact_m"],
                    "linear_solver": r["linear_solver"],
                    "time_ratio_sfepy_over_ours_newton": r["timings_s"]["newton_s"] / o["timings_s"]["newton_s"],
                    "time_ratio_sfepy_over_ours_process_wall": r["process_wall_s"] / o["process_wall_s"],
                    "time_ratio_sfepy_over_ours_process_cpu": r["process_cpu_s"] / o["process_cpu_s"],
                    "accuracy_ratio_b_fit": abs(r["err_b_fit"]) / max(abs(o["err_b_fit"]), 1e-12),
                    "accuracy_ratio_p0_fit": abs(r["err_p0_fit"]) / max(abs(o["err_p0_fit"]), 1e-12),
                }
            )
    if ratios:
        lines += [
            "",
            "Ratios SfePy / ours (time < 1: SfePy faster; |error| ratio < 1: SfePy more accurate):",
            "",
            "| ours | SfePy run | time (Newton) | time (process wall) | time (process CPU) "
            "| abs err b_fit | abs err p0_fit |",
            "|---|---|---|---|---|---|---|",
        ]
        for q in ratios:
            lines.append(
                f"| {q['ours']} | h = {q['sfepy_h_m'] * 1e6:.2f} um, {q['linear_solver']} | "
                f"{q['time_ratio_sfepy_over_ours_newton']:.2f} | {q['time_ratio_sfepy_over_ours_process_wall']:.2f} | "
                f"{q['time_ratio_sfepy_over_ours_process_cpu']:.2f} | "
                f"{q['accuracy_ratio_b_fit']:.2f} | {q['accuracy_ratio_p0_fit']:.2f} |"
            )
    return ratios, lines


def run_comparison(out_dir: Path) -> dict:
    """Both codes at every size, each solve in its own process; writes sfepy_hertz.json / .md."""
    out = Path(out_dir)
    venv = Path(os.environ.get("ROPEFEM_SFEPY_VENV", str(Path.home() / ".cache" / "sfepy-venv")))
    spy = venv / "bin" / "python"
    if not spy.exists():
        res = {
            "skipped": f"SfePy venv not found at {venv} (set ROPEFEM_SFEPY_VENV or create it, see bench/bench_sfepy.py)"
        }
        write_json(out / "sfepy_hertz.json", res)
        return res
    chk = subprocess.run(
        [str(spy), "-c", "import sfepy, gmsh; print(sfepy.__version__)"], capture_output=True, text=True
    )
    if chk.returncode != 0:
        res = {"skipped": f"SfePy not importable in {venv}: {chk.stderr.strip()[-300:]}"}
        write_json(out / "sfepy_hertz.json", res)
        return res
    has_pardiso = subprocess.run([str(spy), "-c", "import pypardiso"], capture_output=True).returncode == 0
    env = dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"))
    hs = [
        float(x)
        for x in os.environ.get("ROPEFEM_SFEPY_H", f"{B_TARGET / 8},{B_TARGET / 16},{B_TARGET / 32}").split(",")
    ]
    runs = []
    work = out / "sfepy_runs"
    work.mkdir(parents=True, exist_ok=True)
    # ours: P2 at the first size (the test_contact_hertz mesh) and P1 at the second (P1 has the
    # node spacing of P2 at twice the element size); SfePy (Q1) at every size
    plan = [("ours", hs[0], "direct", sys.executable, 2)]
    if len(hs) > 1:
        plan.append(("ours", hs[1], "direct", sys.executable, 1))
    for h in hs:
        plan.append(("sfepy", h, "ls.scipy_direct", str(spy), 1))
    if has_pardiso:
        plan += [("sfepy", h, "ls.pypardiso", str(spy), 1) for h in hs]
    for who, h, ls, py, order in plan:
        jp = work / f"{who}_P{order}_{h * 1e6:.1f}um_{ls}.json"
        cmd = [py, str(WORKER), "--worker", who, "--h", repr(h), "--ls", ls, "--order", str(order), "--json", str(jp)]
        print(f"   {who} {'Q1' if who == 'sfepy' else f'P{order}'} h={h * 1e6:.1f} um {ls}", flush=True)
        r = _child(cmd, jp, env if ls != "ls.pypardiso" else dict(os.environ))
        r.update(code=who, h_contact_m=h, linear_solver_requested=ls)
        runs.append(r)
    ratios, lines = tables(runs)
    res = {
        "runs": runs,
        "ratios": ratios,
        "sfepy_venv": str(venv),
        "pypardiso": has_pardiso,
        "loadavg_1_5_15": [round(x, 2) for x in os.getloadavg()],
    }
    write_json(out / "sfepy_hertz.json", res)
    write_text(out / "sfepy_hertz.md", "\n".join(lines) + "\n")
    return {"runs": len(runs), "failed": sum(1 for r in runs if r.get("failed")), "table": str(out / "sfepy_hertz.md")}
