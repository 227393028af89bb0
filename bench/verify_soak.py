"""Soak study of ``ropefem.batch`` (``python -m bench.verify --only soak``): a 100-case batch on
the embedded local cluster (2 worker processes) while a background thread SIGKILLs one dask
worker process every ~20 s, once the cases run (the nanny restarts it).  Written to ``<out>/soak.json`` (and the
batch's manifest to ``<out>/soak-manifest.jsonl``).

The cases are the tests' tiny 1x6 strand at P2 (``stages = "solve"``, a few seconds each), the
axial force swept over 100 distinct values (one shared mesh).  Checked afterwards, each check
recorded and asserted:

* every case is ``done`` and has ``cases/<id>/results.json``;
* no case was computed twice: every ``start`` after a case's first one follows a kill of the
  worker that ran the previous attempt (kill time between the two starts), hence
  sum(starts - 1) <= kills;
* one producing run per case: exactly one ``done`` line per id, and its ``pid`` / ``t_end`` are
  those of ``.accounting/<id>.json`` (a finished task dask re-runs reports the stored run);
* the manifest is consistent: every line parses, every ``done`` id is a batch id, no ``failed``.

Timings are wall seconds on whatever machine runs it (say whether it was shared).
"""

from __future__ import annotations

import collections
import json
import os
import random
import shutil
import signal
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import psutil

from ropefem.batch import case_status, load_batch, read_manifest, run_batch
from ropefem.io import write_json
from ropefem.verification.cases import TINY_1X6_TOML

N_CASES = 100
KILL_EVERY_S = 20.0
RETRIES = 10  # the batch schema's maximum; dask retries and allowed-failures
FORCES_N = [10_000.0 + 300.0 * i for i in range(N_CASES)]  # 10.0 to 39.7 kN
# the tests' tiny strand at P2: ~5 s per case on one core (P1 takes ~0.6 s)
STRAND = TINY_1X6_TOML.replace('name = "tiny-1x6"', 'name = "verify-soak-1x6"').replace("order = 1\n", "order = 2\n")


def _worker_procs() -> list[Any]:
    """The dask worker processes of the embedded cluster: its nannies run in this process and
    spawn the workers (multiprocessing ``spawn``), so they are this process's children whose
    command line is ``spawn_main`` (not the resource tracker, not the mesh pre-build)."""
    procs = []
    for p in psutil.Process(os.getpid()).children(recursive=False):
        try:
            cmd = " ".join(p.cmdline())
            if "spawn_main" in cmd and "resource_tracker" not in cmd and p.status() != psutil.STATUS_ZOMBIE:
                procs.append(p)
        except psutil.Error:  # exited meanwhile
            continue
    return procs


def _running(out_root: Path) -> dict[int, str]:
    """pid -> id of the case it is computing (its latest ``start``, results not yet on disk)."""
    last: dict[int, str] = {}
    for rec in read_manifest(out_root):
        if rec.get("event") == "start":
            last[rec["pid"]] = rec["id"]
    return {pid: cid for pid, cid in last.items() if not (out_root / "cases" / cid / "results.json").is_file()}


class _Killer(threading.Thread):
    """Every ``every_s`` seconds SIGKILL one worker process (preferably one computing a case)."""

    def __init__(self, out_root: Path, ids: list[str], every_s: float, t0: float):
        super().__init__(name="soak-killer", daemon=True)
        self.out_root, self.ids, self.every_s, self.t0 = out_root, ids, every_s, t0
        self.stop = threading.Event()
        self.kills: list[dict[str, Any]] = []
        self.no_worker_found = 0
        self.waited = 0  # rounds without a running case (cluster starting, workers restarting)
        self.error: str | None = None
        self.rng = random.Random(0)

    def _all_done(self) -> bool:
        return all((self.out_root / "cases" / cid / "results.json").is_file() for cid in self.ids)

    def run(self) -> None:
        try:
            while not self.stop.wait(self.every_s):
                if self._all_done():  # the cluster is closing: nothing left to disturb
                    return
                if not (self.out_root / "manifest.jsonl").is_file() or not _running(self.out_root):
                    # not before the cases run: a worker killed while the cluster starts fails
                    # LocalCluster() itself ("Nanny failed to start"), which the batch does not retry
                    self.waited += 1
                    continue
                procs = _worker_procs()
                if not procs:
                    self.no_worker_found += 1
                    continue
                running = _running(self.out_root)
                busy = [p for p in procs if p.pid in running]
                victim = self.rng.choice(busy or procs)
                age = time.time() - victim.create_time()
                try:
                    os.kill(victim.pid, signal.SIGKILL)
                except ProcessLookupError:
                    continue
                t = time.time()
                self.kills.append(
                    {
                        "t": t,
                        "t_rel_s": round(t - self.t0, 2),
                        "pid": victim.pid,
                        "worker_age_s": round(age, 2),
                        "case": running.get(victim.pid),
                    }
                )
        except Exception as exc:  # noqa: BLE001 - reported by the checks
            self.error = f"{type(exc).__name__}: {exc}"


def _manifest_lines(out_root: Path) -> tuple[list[dict[str, Any]], int]:
    records, bad = [], 0
    for line in (out_root / "manifest.jsonl").read_text().splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            bad += 1
    return records, bad


def _check(batch: Any, out_root: Path, result: Any, kills: list[dict[str, Any]]) -> tuple[dict, list[str]]:
    """The figures and checks of the finished batch; the list of violated checks."""
    ids = batch.ids
    idset = set(ids)
    records, unparsable = _manifest_lines(out_root)
    bad: list[str] = []  # each check below appends what it finds violated, in this order

    status = case_status(out_root, ids)
    missing, unconverged = _check_cases(out_root, ids, status, result, bad)
    starts, dones, failed = _events(records)
    _check_manifest(idset, starts, dones, failed, unparsable, bad)
    extra = _check_starts(ids, starts, kills, bad)
    rerun_reported = _check_done_events(out_root, ids, starts, dones, kills, bad)

    times = [d[0]["time_s"] for d in dones.values() if d and d[0].get("time_s") is not None]
    cpus = [d[0]["cpu_s"] for d in dones.values() if d and d[0].get("cpu_s") is not None]
    killed_cases = sorted({k["case"] for k in kills if k["case"]})
    stale = [p.name for p in (out_root / "cases").iterdir() if p.name.startswith(".")]
    restart = _restart_delays(records, kills)
    figures = {
        "n_cases": len(ids),
        "n_distinct_ids": len(idset),
        "n_done": sum(s == "done" for s in status.values()),
        "n_results_json": len(ids) - len(missing),
        "n_unconverged": len(unconverged),
        "n_kills": len(kills),
        "n_kills_hitting_a_case": sum(1 for k in kills if k["case"]),
        "killed_cases": killed_cases,
        "n_start_events": sum(len(s) for s in starts.values()),
        "extra_starts": extra,
        "n_extra_starts": sum(extra.values()),
        "n_done_events": sum(len(d) for d in dones.values()),
        "n_failed_events": len(failed),
        "n_unparsable_manifest_lines": unparsable,
        "n_manifest_lines": len(records) + unparsable,
        "done_reported_from_stored_accounting": sorted(set(rerun_reported)),
        "ran_reported_by_run_batch": len(result.ran),
        "stale_staging_dirs_left": len(stale),
        "case_time_mean_s": round(sum(times) / len(times), 3) if times else None,
        "case_time_max_s": round(max(times), 3) if times else None,
        "case_cpu_mean_s": round(sum(cpus) / len(cpus), 3) if cpus else None,
        "case_cpu_total_s": round(sum(cpus), 1) if cpus else None,
        "kill_to_restarted_worker_start_s": [
            round(min(restart), 2),
            round(sum(restart) / len(restart), 2),
            round(max(restart), 2),
        ]
        if restart
        else None,  # min, mean, max
        "run_batch_wall_s": round(result.wall_s, 2),
        "wall_per_case_s": round(result.wall_s / len(ids), 3),
    }
    return figures, bad


def _check_cases(out_root: Path, ids: list[str], status: dict, result: Any, bad: list[str]):
    """Every case done, with a results.json whose levels converged; (missing, unconverged) ids."""
    not_done = sorted(cid for cid, s in status.items() if s != "done")
    missing = sorted(cid for cid in ids if not (out_root / "cases" / cid / "results.json").is_file())
    unconverged = []
    for cid in sorted(set(ids) - set(missing)):
        res = json.loads((out_root / "cases" / cid / "results.json").read_text())
        if not all(lv.get("converged") for lv in res.get("levels") or [res]):
            unconverged.append(cid)
    if not_done:
        bad.append(f"{len(not_done)} case(s) not done: {not_done[:5]}")
    if missing:
        bad.append(f"{len(missing)} case(s) without results.json: {missing[:5]}")
    if set(result.status.values()) != {"done"}:
        bad.append(f"run_batch reported statuses {collections.Counter(result.status.values())}")
    return missing, unconverged


def _events(records: list[dict[str, Any]]):
    """The manifest's start and done lines per case id, and its failed lines."""
    starts: dict[str, list[dict[str, Any]]] = collections.defaultdict(list)
    dones: dict[str, list[dict[str, Any]]] = collections.defaultdict(list)
    failed = [r for r in records if r.get("event") == "failed"]
    for r in records:
        if r.get("event") == "start":
            starts[r["id"]].append(r)
        elif r.get("event") == "done":
            dones[r["id"]].append(r)
    return starts, dones, failed


def _check_manifest(idset: set[str], starts, dones, failed, unparsable: int, bad: list[str]) -> None:
    """Every line parses, nothing failed, every id named is one of the batch's."""
    if unparsable:
        bad.append(f"{unparsable} manifest line(s) do not parse")
    if failed:
        bad.append(f"{len(failed)} failed event(s): {[(r['id'], r.get('error')) for r in failed][:5]}")
    foreign = sorted((set(starts) | set(dones)) - idset)
    if foreign:
        bad.append(f"manifest names case ids not in the batch: {foreign[:5]}")


def _check_starts(ids: list[str], starts, kills: list[dict[str, Any]], bad: list[str]) -> dict[str, int]:
    """Every case started, and every extra start is explained by a kill of the previous attempt's
    worker while it ran; the extra starts per case."""
    extra = {cid: len(s) - 1 for cid, s in starts.items() if len(s) > 1}
    unexplained = []
    for cid, ss in starts.items():
        ss = sorted(ss, key=lambda r: r["t"])
        for a, b in zip(ss, ss[1:]):
            if not any(k["pid"] == a["pid"] and a["t"] <= k["t"] <= b["t"] for k in kills):
                unexplained.append({"id": cid, "pid": a["pid"], "start": a["t"], "next_start": b["t"]})
    no_start = sorted(cid for cid in ids if not starts.get(cid))
    if unexplained:
        bad.append(f"{len(unexplained)} re-computation(s) not explained by a kill: {unexplained[:3]}")
    if sum(extra.values()) > len(kills):
        bad.append(f"{sum(extra.values())} extra start(s) but only {len(kills)} kill(s)")
    if no_start:
        bad.append(f"{len(no_start)} case(s) never started: {no_start[:5]}")
    return extra


def _check_done_events(out_root: Path, ids: list[str], starts, dones, kills, bad: list[str]) -> list[str]:
    """One producing run per case: one done line, carrying the stored accounting of that run (the
    last attempt that started); the ids whose done line reports a run re-done after a kill."""
    done_counts = {cid: len(dones.get(cid, [])) for cid in ids}
    not_one_done = sorted(cid for cid, n in done_counts.items() if n != 1)
    if not_one_done:
        bad.append(
            f"{len(not_one_done)} case(s) without exactly one done event: "
            f"{[(c, done_counts[c]) for c in not_one_done[:5]]}"
        )
    acc_mismatch, skipped_done, rerun_reported = [], [], []
    for cid in ids:
        path = out_root / ".accounting" / f"{cid}.json"
        acc = json.loads(path.read_text()) if path.is_file() else None
        for d in dones.get(cid, []):
            if d.get("skipped"):
                skipped_done.append(cid)
            if acc is None or d.get("pid") != acc.get("pid") or d.get("t_end") != acc.get("t_end"):
                acc_mismatch.append(
                    {
                        "id": cid,
                        "done_pid": d.get("pid"),
                        "done_t_end": d.get("t_end"),
                        "accounting": None if acc is None else {"pid": acc["pid"], "t_end": acc["t_end"]},
                    }
                )
            elif any(k["pid"] == acc["pid"] and acc["t_end"] <= k["t"] <= d["t"] for k in kills):
                rerun_reported.append(cid)  # finished, its worker killed before the client recorded it
        # the producing run is the last attempt that started
        if acc is not None and starts.get(cid):
            last = max(starts[cid], key=lambda r: r["t"])
            if last["pid"] != acc["pid"]:
                acc_mismatch.append({"id": cid, "last_start_pid": last["pid"], "accounting_pid": acc["pid"]})
    if skipped_done:
        bad.append(f"{len(skipped_done)} done event(s) with skipped = true (accounting lost): {skipped_done[:5]}")
    if acc_mismatch:
        bad.append(f"{len(acc_mismatch)} done event(s) not matching the producing run's accounting: {acc_mismatch[:3]}")
    return rerun_reported


def _restart_delays(records: list[dict[str, Any]], kills: list[dict[str, Any]]) -> list[float]:
    """Per kill: seconds to the first case started by a worker pid not seen before the kill (the
    restarted one)."""
    restart = []
    for k in kills:
        seen = {r["pid"] for r in records if r.get("event") == "start" and r["t"] <= k["t"]}
        later = [r["t"] for r in records if r.get("event") == "start" and r["t"] > k["t"] and r["pid"] not in seen]
        if later:
            restart.append(min(later) - k["t"])
    return restart


def soak(out_dir: Path, n_cases: int = N_CASES, kill_every_s: float = KILL_EVERY_S, workers: int = 2) -> dict[str, Any]:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="ropefem-soak-"))
    try:
        (work / "base.toml").write_text(STRAND)
        forces = [10_000.0 + 30_000.0 * i / n_cases for i in range(n_cases)] if n_cases != N_CASES else FORCES_N
        (work / "soak.toml").write_text(
            f'name = "soak"\nbase_case = "base.toml"\nstages = "solve"\nretries = {RETRIES}\n'
            f'[sweep]\n"load.axial_force_N" = {forces!r}\n'
        )
        batch = load_batch(work / "soak.toml")
        assert len(set(batch.ids)) == n_cases, f"expected {n_cases} distinct cases, got {len(set(batch.ids))}"
        out_root = work / "out"
        t0 = time.time()
        killer = _Killer(out_root, batch.ids, kill_every_s, t0)
        killer.start()
        try:
            result = run_batch(batch, out_root, workers=workers, cache_dir=work / "cache", progress=False)
        finally:
            killer.stop.set()
            killer.join()
        wall = time.time() - t0
        time.sleep(1.0)
        left = [p.pid for p in _worker_procs()]
        shutil.copyfile(out_root / "manifest.jsonl", out_dir / "soak-manifest.jsonl")
        figures, bad = _check(batch, out_root, result, killer.kills)
        if killer.error:
            bad.append(f"the killer thread failed: {killer.error}")
        if not killer.kills:
            bad.append(f"no worker was killed (no worker process found {killer.no_worker_found} times)")
        res = {
            "date": time.strftime("%Y-%m-%d", time.localtime(t0)),
            "cores": os.cpu_count(),
            "workers": workers,
            "case": "tiny 1x6 strand (ropefem.verification.cases.TINY_1X6_TOML), P2, stages = solve",
            "axial_force_N": [forces[0], forces[-1]],
            "retries": RETRIES,
            "kill_every_s": kill_every_s,
            "wall_s": round(wall, 2),
            **figures,
            "worker_processes_left_after": left,
            "killer_rounds_without_a_running_case": killer.waited,
            "kills": killer.kills,
            "checks_failed": bad,
            "ok": not bad,
        }
        write_json(out_dir / "soak.json", res)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    if bad:
        raise AssertionError("soak: " + "; ".join(bad))
    return res


def run(out_dir: Path) -> dict:
    res = soak(out_dir)
    return {
        k: res[k]
        for k in (
            "n_cases",
            "n_done",
            "n_kills",
            "n_kills_hitting_a_case",
            "n_start_events",
            "n_extra_starts",
            "case_time_mean_s",
            "wall_per_case_s",
            "wall_s",
            "ok",
        )
    }
