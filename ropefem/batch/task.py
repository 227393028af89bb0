"""One batch case on a worker: run it into ``OUT/cases/<id>`` and account for its CPU."""

from __future__ import annotations

import json
import os
import resource
import socket
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..fsops import fault_point
from ..io import write_json
from ..pipeline import run_case
from .manifest import _manifest_append, read_manifest


@contextmanager
def _quiet() -> Iterator[None]:
    old = os.environ.get("ROPEFEM_QUIET")
    os.environ["ROPEFEM_QUIET"] = "1"
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("ROPEFEM_QUIET", None)
        else:
            os.environ["ROPEFEM_QUIET"] = old


def execute_case(task: dict[str, Any]) -> dict[str, Any]:
    """Run one batch case (on a worker).  ``task``: id, case, out_root, cache_dir, stages, render.

    Skips a case whose result already exists; otherwise logs a ``start`` line and runs the
    pipeline into ``out_root/cases/<id>`` (published atomically).  Exceptions propagate, so
    dask retries them.
    """

    task_t0 = time.time()
    out_root = Path(task["out_root"])
    final = out_root / "cases" / task["id"]
    # the accounting of the run that produced the results: dask re-runs a finished task whose
    # result was still on a worker that then died (before the client fetched it); the re-run
    # finds the case on disk and reports that run's accounting, not a second one
    accounting = out_root / ".accounting" / f"{task['id']}.json"
    if (final / "results.json").is_file():
        try:
            return json.loads(accounting.read_text())
        except (OSError, ValueError):  # killed between publishing the case and writing its accounting
            return _recovered_accounting(out_root, task["id"], final, accounting)
    _manifest_append(
        out_root / "manifest.jsonl",
        {"event": "start", "id": task["id"], "pid": os.getpid(), "host": socket.gethostname(), "t": time.time()},
    )
    t0, r0 = time.perf_counter(), _usage()
    with _quiet():
        res = run_case(
            task["case"],
            final,
            stages=task["stages"],
            cache_dir=task["cache_dir"],
            render=task["render"],
            report=True,
            progress=False,
        )
    fault_point("batch:after-publish")
    use = {k: round(v - r0[k], 3) for k, v in _usage().items()}
    # a small dict: the results are on disk, only the accounting travels back to the client
    stage_s = {
        k: round(v, 3)
        for k, v in res.timings.items()
        if k.endswith("_s") and isinstance(v, (int, float)) and not isinstance(v, bool)
    }
    rec = {
        "id": task["id"],
        "skipped": False,
        "time_s": time.perf_counter() - t0,
        "cpu_s": use["cpu_s"],
        "usage": use,
        "stage_s": stage_s,
        "pid": os.getpid(),
        "host": socket.gethostname(),
        "t_start": task_t0,
        "t_end": time.time(),
    }
    write_json(accounting, rec)
    return rec


def _recovered_accounting(out_root: Path, cid: str, final: Path, accounting: Path) -> dict[str, Any]:
    """The accounting of a case whose producing run died right after publishing it: its last
    ``start`` line (pid, host, start time), its ``timings.json`` (wall time) and the time its
    results were published; CPU figures are lost.  Stored, so a later re-run reports the same."""
    start = next((r for r in reversed(read_manifest(out_root)) if r.get("event") == "start" and r.get("id") == cid), {})
    try:
        wall = json.loads((final / "timings.json").read_text()).get("total_s")
    except (OSError, ValueError):
        wall = None
    rec = {
        "id": cid,
        "skipped": False,
        "recovered": True,
        "time_s": wall,
        "cpu_s": None,
        "pid": start.get("pid"),
        "host": start.get("host"),
        "t_start": start.get("t"),
        "t_end": (final / "results.json").stat().st_mtime,
    }
    write_json(accounting, rec)
    return rec


def _usage() -> dict[str, float]:
    """CPU seconds (all threads of this process; user + system), page faults and context switches."""

    ru = resource.getrusage(resource.RUSAGE_SELF)
    return {
        "cpu_s": ru.ru_utime + ru.ru_stime,
        "user_s": ru.ru_utime,
        "sys_s": ru.ru_stime,
        "minor_faults": float(ru.ru_minflt),
        "invol_switches": float(ru.ru_nivcsw),
        "vol_switches": float(ru.ru_nvcsw),
    }
