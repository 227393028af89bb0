"""Parameter sweeps on dask.distributed: resumable, atomic, never losing a case.

A batch file (TOML) names a base case and sweeps over its keys; the cartesian product of the
sweeps is the list of cases::

    name = "dd-sweep"
    base_case = "../cases/1x6-sheave.toml"     # relative to this file
    stages = "full"                            # or "solve": mesh + one solve at load.axial_force_N
    [sweep]
    "placement.sheave_pitch_diameter_m" = [0.4, 0.632, 1.0]
    "load.axial_force_N" = [2.0e4, 4.0e4]
    "strand.layers[0].lay_length_m" = [0.1, 0.2]   # an array-of-tables entry by index

Every expanded case is validated before anything runs (one-line error, exit 2).  Each case
gets a content-hash id (:func:`ropefem.pipeline.case_key`) and its own output folder
``OUT/cases/<id>/`` — the same layout as ``ropefem run`` — assembled under a temporary name and
renamed into place when complete, so a folder with ``results.json`` is a finished case and a
re-run skips it (checked before submitting and again inside the task).  ``OUT/manifest.jsonl``
is an append-only log: workers add a ``start`` line per attempt, the client adds ``done`` /
``failed`` with timing and the error.  Exceptions and worker crashes are retried (dask
``retries`` and the scheduler's ``allowed-failures``), then recorded as failed.  Cases that
differ only in the load share one mesh through the pipeline's content-hash cache (built
under a file lock; the others wait and reuse it).  Cases run round-robin over their meshes, and
with the embedded local cluster every mesh is built first, in fresh subprocesses, while the
cluster starts.
Each local worker runs one thread with :func:`worker_environ` (one BLAS/numba thread, one
malloc arena, huge pages); each case's CPU accounting goes to the manifest.

``OUT`` (and the cache) must be on a filesystem every worker sees: the workers write there.
"""

from __future__ import annotations

import copy
import csv
import io
import itertools
import json
import math
import os
import re
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .case import check_input_file, read_toml, strand_case_spec
from .folders import BATCH_LOCK, claim_batch_folder, recover_leftovers
from .fsops import fault_point
from .io import atomic_path, write_json, write_text
from .schema import Bool, CaseError, Int, Name, Section, Str, Table, validate

__all__ = [
    "Batch",
    "BATCH_SPEC",
    "load_batch",
    "set_key",
    "execute_case",
    "run_batch",
    "case_status",
    "write_summary",
    "read_manifest",
    "worker_environ",
    "dask_setup",
]

BATCH_SPEC = Section(
    {
        "name": Name(doc="batch name, used for the default output folder results/batch-<name>"),
        "description": Str(default="", doc="free text"),
        "base_case": Str(doc="strand case file the sweeps modify, relative to the batch file"),
        "stages": Str(
            default="full", choices=("full", "solve"), doc="full pipeline, or mesh + one solve at load.axial_force_N"
        ),
        "render": Bool(default=False, doc="write the PNG renders of every case"),
        "retries": Int(default=2, ge=0, le=10, doc="extra attempts for a case that raises or crashes its worker"),
        "sweep": Section({}, doc="dotted case key -> list of values (cartesian product)"),
    },
    doc="batch file",
)

#: the largest sweep accepted (cases after expansion); a larger one is refused before any work
MAX_CASES = 10_000
_KEY_RE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$")


@dataclass
class Batch:
    name: str
    path: Path
    base_case: Path
    stages: str
    render: bool
    retries: int
    sweep: dict[str, list[Any]]
    cases: list[dict[str, Any]] = field(default_factory=list)  # validated case dicts
    params: list[dict[str, Any]] = field(default_factory=list)  # the swept values of each
    ids: list[str] = field(default_factory=list)


def _parse_key(key: str, where: str = "sweep.") -> list[tuple[str, int | None]]:
    parts = []
    for token in key.split("."):
        m = _KEY_RE.match(token)
        if not m:
            raise CaseError(
                f"{where}{key}",
                key,
                "a dotted case key such as 'load.axial_force_N' or 'strand.layers[0].lay_length_m'",
                "malformed key",
            )
        parts.append((m.group(1), int(m.group(2)) if m.group(2) is not None else None))
    return parts


def _check_key(key: str, where: str = "sweep.") -> list[tuple[str, int | None]]:
    """Resolve ``key`` against the strand case spec (unknown keys are errors)."""
    parts = _parse_key(key, where)
    spec: Any = strand_case_spec()
    for i, (name, index) in enumerate(parts):
        fields = spec.fields if isinstance(spec, Section) else {}
        if name not in fields:
            raise CaseError(f"{where}{key}", name, "keys " + ", ".join(fields), "unknown case key")
        spec = fields[name]
        if isinstance(spec, Table):
            if index is None:
                raise CaseError(f"{where}{key}", name, f"{name}[index]", "array of tables needs an index")
            spec = spec.item
        elif index is not None:
            raise CaseError(f"{where}{key}", f"{name}[{index}]", name, "not an array of tables")
    if isinstance(spec, (Section, Table)):
        raise CaseError(f"{where}{key}", key, "a key holding a value, not a table", "not a value")
    return parts


def set_key(data: dict[str, Any], key: str, value: Any, where: str = "sweep.") -> dict[str, Any]:
    """A deep copy of the raw case ``data`` with dotted ``key`` set to ``value``."""
    out = copy.deepcopy(data)
    node: Any = out
    parts = _parse_key(key, where)
    for depth, (name, index) in enumerate(parts):
        last = depth == len(parts) - 1
        if index is not None:
            seq = node.get(name)
            if not isinstance(seq, list) or index >= len(seq):
                have = len(seq) if isinstance(seq, list) else 0
                raise CaseError(f"{where}{key}", index, f"an index below {have}", "no such entry in the base case")
            node = seq[index]
            if last:
                raise CaseError(f"{where}{key}", key, "a key holding a value", "not a value")
            continue
        if last:
            node[name] = value
        else:
            node = node.setdefault(name, {})
            if not isinstance(node, dict):
                raise CaseError(f"{where}{key}", node, "a table", "not a table in the base case")
    return out


def _check_values(key: str, values: Any) -> list[Any]:
    if not isinstance(values, list) or not values:
        raise CaseError(f"sweep.{key}", values, "a non-empty list of values", "expected a list")
    for v in values:
        if isinstance(v, (dict, list)):
            raise CaseError(f"sweep.{key}", v, "numbers, strings or booleans", "not a scalar")
    return values


def load_batch(path: str | Path) -> Batch:
    """Read a batch file, expand and validate every case (nothing is written)."""
    from .case import validate_case
    from .pipeline import case_key, has_duty_cycle, load_source

    path = Path(path)
    raw = read_toml(path)
    sweep_raw = raw.get("sweep", {})
    if not isinstance(sweep_raw, dict):
        raise CaseError("sweep", sweep_raw, "a table of key = [values]", "expected a table")
    head = validate(BATCH_SPEC, {k: v for k, v in raw.items() if k != "sweep"} | {"sweep": {}})
    base = Path(head["base_case"])
    base = (base if base.is_absolute() else path.resolve().parent / base).resolve()
    check_input_file(base, "base_case", head["base_case"])
    base_raw = read_toml(base)
    sweep: dict[str, list[Any]] = {}
    for key, values in sweep_raw.items():
        _check_key(key)
        sweep[key] = _check_values(key, values)
    n = math.prod(len(v) for v in sweep.values()) if sweep else 1
    if n > MAX_CASES:
        raise CaseError(
            "sweep", f"{n} cases", f"at most {MAX_CASES} cases per batch (split the sweep)", "sweep too large:"
        )
    batch = Batch(
        name=head["name"],
        path=path.resolve(),
        base_case=base.resolve(),
        stages=head["stages"],
        render=head["render"],
        retries=head["retries"],
        sweep=sweep,
    )
    keys = list(sweep)
    sources: dict[tuple, dict[str, Any] | None] = {}
    for i, combo in enumerate(itertools.product(*(sweep[k] for k in keys))):
        data = base_raw
        params = dict(zip(keys, combo))
        for k, v in params.items():
            data = set_key(data, k, v)
        try:
            case = validate_case(data, batch.base_case)
            source = None
            if batch.stages == "full" and has_duty_cycle(case):
                dc = case["duty_cycle"]
                ref = (dc["machine_case"], dc.get("loads_csv"))
                if ref not in sources:
                    sources[ref] = load_source(case)
                source = sources[ref]
        except CaseError as exc:
            where = f"sweep case {i}" if params else "base case"
            raise CaseError(
                f"{exc.path} ({where}: {_params_text(params)})" if params else exc.path,
                exc.value,
                exc.allowed,
                exc.problem,
            ) from None
        batch.cases.append(case)
        batch.params.append(params)
        batch.ids.append(case_key(case, source, batch.stages))
    return batch


def parse_value(text: str) -> Any:
    """A TOML value (``2.0e4``, ``true``, ``"S"``); anything else is taken as a string."""
    from .case import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def load_case_with(path: str | Path, overrides: Sequence[str] = ()) -> dict[str, Any]:
    """:func:`ropefem.case.load_case` with ``KEY=VALUE`` overrides (``ropefem run --set``)."""
    from .case import load_case, validate_case

    if not overrides:
        return load_case(path)
    data = read_toml(path)
    for item in overrides:
        key, eq, text = item.partition("=")
        key = key.strip()
        if not eq or not key:
            raise CaseError("--set", item, "KEY=VALUE, e.g. fatigue.n_load_levels=3", "malformed override")
        _check_key(key, where="--set ")
        data = set_key(data, key, parse_value(text.strip()), where="--set ")
    return validate_case(data, path)


def _params_text(params: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v!r}" for k, v in params.items())


# ----------------------------------------------------------------------------- the task


def _manifest_append(path: Path, record: dict[str, Any]) -> None:
    """One JSON line, appended with a single write under an exclusive lock."""
    import fcntl

    line = (json.dumps(record, sort_keys=True, default=str) + "\n").encode()
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        os.write(fd, line)
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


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
    from .pipeline import run_case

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
    import resource

    ru = resource.getrusage(resource.RUSAGE_SELF)
    return {
        "cpu_s": ru.ru_utime + ru.ru_stime,
        "user_s": ru.ru_utime,
        "sys_s": ru.ru_stime,
        "minor_faults": float(ru.ru_minflt),
        "invol_switches": float(ru.ru_nivcsw),
        "vol_switches": float(ru.ru_nvcsw),
    }


# ----------------------------------------------------------------------------- status, summary


def read_manifest(out_root: Path) -> list[dict[str, Any]]:
    path = Path(out_root) / "manifest.jsonl"
    if not path.is_file():
        return []
    records = []
    for line in path.read_text().splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:  # a line cut by a kill: ignore it
            continue
    return records


def case_status(out_root: Path, ids: Sequence[str]) -> dict[str, str]:
    """done (results on disk) / failed (last attempt failed) / pending, per case id."""
    last: dict[str, str] = {}
    for rec in read_manifest(out_root):
        if rec.get("event") in ("done", "failed"):
            last[rec["id"]] = rec["event"]
    out = {}
    for cid in ids:
        if (Path(out_root) / "cases" / cid / "results.json").is_file():
            out[cid] = "done"
        else:
            out[cid] = "failed" if last.get(cid) == "failed" else "pending"
    return out


def _strand_diameter_m(case: dict[str, Any]) -> float:
    from geometry.spec import strand_radius

    return 2.0 * strand_radius(case["strand"])


def _row(batch: Batch, i: int, status: str, out_root: Path) -> dict[str, Any]:
    cid, case = batch.ids[i], batch.cases[i]
    row: dict[str, Any] = {"id": cid, "status": status, **batch.params[i]}
    pl = case["placement"]
    row["D_over_d"] = pl["sheave_pitch_diameter_m"] / _strand_diameter_m(case) if pl["kind"] == "sheave" else None
    res_path = out_root / "cases" / cid / "results.json"
    if status == "done" and res_path.is_file():
        res = json.loads(res_path.read_text())
        levels = res.get("levels") or []
        top = max(levels, key=lambda lv: lv["axial_force_N"] or 0.0) if levels else {}
        row.update(
            {
                "axial_force_N": top.get("axial_force_N"),
                "max_von_mises_Pa": top.get("max_von_mises_Pa"),
                "max_principal_Pa": top.get("max_principal_Pa"),
                "converged": all(bool(lv.get("converged")) for lv in levels) if levels else None,
                "newton_iterations": top.get("newton_iterations"),
                "n_flags": len(res.get("flags") or []),
            }
        )
        fat = res.get("fatigue") or {}
        summ = fat.get("summary", {}) if isinstance(fat.get("summary"), dict) else {}
        for k in sorted(summ):
            if isinstance(summ[k], (int, float)) and not isinstance(summ[k], bool):
                row[f"fatigue.{k}"] = summ[k]
    return row


def write_summary(batch: Batch, out_root: Path) -> tuple[Path, list[Path]]:
    """``summary.csv`` (one row per case, in expansion order) and plots of the peak von Mises
    against each swept number (and against D/d when the sheave diameter is swept)."""
    status = case_status(out_root, batch.ids)
    rows = [_row(batch, i, status[cid], out_root) for i, cid in enumerate(batch.ids)]
    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else (repr(r[k]) if isinstance(r[k], float) else r[k])) for k in cols})
    csv_path = write_text(out_root / "summary.csv", buf.getvalue())
    return csv_path, _plots(batch, rows, out_root / "plots")


def _plots(batch: Batch, rows: list[dict[str, Any]], folder: Path) -> list[Path]:
    done = [r for r in rows if r["status"] == "done" and r.get("max_von_mises_Pa") is not None]
    xs: list[tuple[str, str]] = []
    for key, values in batch.sweep.items():
        if len(set(values)) > 1 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            xs.append((key, key))
    if "placement.sheave_pitch_diameter_m" in batch.sweep and any(r["D_over_d"] for r in done):
        xs.append(("D_over_d", "D/d (d = strand diameter)"))
    if not done or not xs:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    for col, label in xs:
        others = [
            k for k in batch.sweep if k != col and not (col == "D_over_d" and k == "placement.sheave_pitch_diameter_m")
        ]
        groups: dict[tuple, list[dict[str, Any]]] = {}
        for r in done:
            groups.setdefault(tuple(r[k] for k in others), []).append(r)
        fig, ax = plt.subplots(figsize=(7, 4.5), dpi=100)
        for gkey, grp in sorted(groups.items(), key=lambda kv: repr(kv[0])):
            grp = sorted(grp, key=lambda r: r[col])
            lab = (
                ", ".join(
                    f"{k.split('.')[-1]}={v:g}" if isinstance(v, float) else f"{k.split('.')[-1]}={v}"
                    for k, v in zip(others, gkey)
                )
                or None
            )
            ax.plot([r[col] for r in grp], [r["max_von_mises_Pa"] / 1e6 for r in grp], "o-", label=lab)
        ax.set_xlabel(label)
        ax.set_ylabel("peak von Mises at top load (MPa)")
        ax.set_title(f"{batch.name}: peak von Mises against {label}")
        ax.grid(alpha=0.3)
        if len(groups) > 1:
            ax.legend(fontsize=8)
        fig.tight_layout()
        safe = re.sub(r"[^A-Za-z0-9_]+", "_", col).strip("_")
        path = folder / f"von_mises_vs_{safe}.png"
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:
            fig.savefig(tmp, metadata={"Software": None})
        plt.close(fig)
        written.append(path)
    return written


# ----------------------------------------------------------------------------- driver


@contextmanager
def _batch_lock(out_root: Path) -> Iterator[None]:
    import fcntl

    fh = open(out_root / BATCH_LOCK, "a+")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.close()
        raise CaseError(
            "--out",
            str(out_root),
            "a folder no other ropefem batch is using",
            "another batch is running on this output folder",
        ) from None
    try:
        yield
    finally:
        fcntl.flock(fh, fcntl.LOCK_UN)
        fh.close()


def _clean_stale(out_root: Path) -> None:
    """Remove half-built case folders a killed run left behind (only what ropefem wrote in them)."""
    recover_leftovers(out_root / "cases")


@dataclass
class BatchResult:
    status: dict[str, str]
    ran: list[str]
    skipped: list[str]
    failed: dict[str, str]
    summary_csv: Path
    plots: list[Path]
    wall_s: float


#: malloc setting of the local workers (and of the benchmark's serial run): transparent huge
#: pages for glibc's heap.  SuperLU allocates its factors with malloc on every Newton step; with
#: 4 KiB pages that is ~2.1e5 page faults per 1x6 P1 case, with THP ~9e3, and the case takes
#: 10-20 % less CPU (measured, docs/pipeline.md).  glibc >= 2.35; older ones ignore it.
MALLOC_TUNABLE = "glibc.malloc.hugetlb=1"


def worker_environ(base: dict[str, str] | None = None) -> dict[str, str]:
    """Environment for a batch worker process (one worker per core).

    * one thread for BLAS/OpenMP and for ropefem's numba kernels (``ROPEFEM_THREADS``, which
      otherwise takes min(cores, 4) threads *per worker*: 2 workers x 2 threads on 2 cores).
      Not ``NUMBA_NUM_THREADS``: the nannies of a local cluster apply this environment in the
      client process too, and numba refuses to run once that variable changes after its threads
      started (every later compiled kernel in the client raised);
    * one malloc arena: the case runs in a dask executor thread, and glibc gives non-main
      threads their own arenas of 64 MiB heaps that are trimmed and re-faulted: 3-5x the page
      faults of the same case in a main thread (measured); with one arena a worker behaves
      like the serial process;
    * :data:`MALLOC_TUNABLE` added to any ``GLIBC_TUNABLES`` already set.
    """
    base = dict(os.environ if base is None else base)
    tun = base.get("GLIBC_TUNABLES", "")
    if "glibc.malloc.hugetlb" not in tun:
        tun = ":".join(t for t in (tun, MALLOC_TUNABLE) if t)
    return {
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "ROPEFEM_THREADS": "1",
        "MALLOC_ARENA_MAX": "1",
        "GLIBC_TUNABLES": tun,
    }


def _worker_config(retries: int) -> dict[str, Any]:
    """dask settings of the embedded local cluster (scheduler, nannies and workers)."""
    return {
        # a crashed worker counts as a failure of the task it ran: retry it `retries` times,
        # then report it (KilledWorker) instead of poisoning the whole batch
        "distributed.scheduler.allowed-failures": retries,
        # a worker holds only the case it runs, so a crash blames that case alone; tasks start
        # in submission order (see _order)
        "distributed.scheduler.worker-saturation": 1.0,
        # the statistical profiler samples every thread each 10 ms: ~10 % of a GIL-bound FE solve
        "distributed.worker.profile.enabled": False,
        # the event loop of a worker wakes for these; each wake-up takes the GIL from the case's
        # thread (measured: 22 k voluntary context switches in 8 cases with the defaults, 2.7 k now)
        "distributed.admin.tick.interval": "1s",
        "distributed.admin.system-monitor.interval": "2s",
        "distributed.worker.memory.monitor-interval": "500ms",
        # no MALLOC_TRIM_THRESHOLD_=65536 (dask's default): it also switches off glibc's adaptive
        # mmap threshold, and a case took 20-40 % more CPU with it; see worker_environ()
        "distributed.nanny.pre-spawn-environ": worker_environ(),
        # import the stages while the cluster starts (and the client meshes), not in the first case
        "distributed.worker.preload": ["ropefem.batch"],
        "distributed.worker.daemon": False,
        "distributed.logging.distributed": "error",
    }


def dask_setup(worker: Any = None) -> None:
    """Worker preload hook (``distributed.worker.preload``): import the stage modules named in
    ``$ROPEFEM_PRELOAD_STAGES`` so the first case does not pay for the imports.  Never fails."""
    from .pipeline import get_stage

    names = list(filter(None, os.environ.get("ROPEFEM_PRELOAD_STAGES", "").split(",")))
    for name in names:
        try:
            get_stage(name)
        except Exception:  # noqa: BLE001 - the case itself reports a missing stage
            pass
    if "solve_case" in names:
        # the FE stage's lazy imports and numba kernel loads (~0.9 s of a first case), done
        # while the client still builds the meshes (the workers wait for them anyway). Measured,
        # 8 x 18 s cases: the first case of each worker then costs what the others do and the
        # cases start no later; with 8 x 6 s cases (mesh ready sooner) it is about neutral. A
        # background thread instead was slower in the one run tried: the workers took their
        # first case 0.9 s later (the warm-up holds the GIL while the worker registers).
        try:
            from .fem.warmup import warm_up

            warm_up()
        except Exception:  # noqa: BLE001 - an optimisation only
            pass


def _client(
    scheduler: str | None, workers: int, dashboard: bool, retries: int, stages: Sequence[str] = ()
) -> tuple[Any, Any]:
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError) as exc:
            raise CaseError(
                "--scheduler",
                scheduler,
                "a running dask scheduler (dask scheduler; dask worker ADDRESS)",
                f"cannot connect ({type(exc).__name__})",
            ) from None
    config = _worker_config(retries)
    config["distributed.nanny.pre-spawn-environ"]["ROPEFEM_PRELOAD_STAGES"] = ",".join(stages)
    with dask.config.set(config):
        import warnings

        with warnings.catch_warnings():  # "port 8787 in use" of the scheduler's loopback health server
            warnings.simplefilter("ignore", UserWarning)
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address="127.0.0.1:8787" if dashboard else None,
                silence_logs=40,
            )
        return Client(cluster), cluster


def _task_error(fut: Any, res: Any) -> BaseException:
    """The exception of a failed future, with a clear message for a worker that kept dying."""
    from distributed import KilledWorker

    exc = res[1] if isinstance(res, tuple) and len(res) == 3 else res
    if not isinstance(exc, BaseException):
        try:
            exc = fut.exception()
        except Exception as other:  # noqa: BLE001 - any failure of the future is the error reported
            exc = other
    if isinstance(exc, KilledWorker):
        return RuntimeError(
            "the worker process died on every attempt (a crash: segfault, out of memory, os._exit); see the worker logs"
        )
    return exc


def run_batch(
    batch: Batch,
    out_root: str | Path,
    *,
    scheduler: str | None = None,
    workers: int = 2,
    dashboard: bool = False,
    cache_dir: str | Path | None = None,
    progress: bool = True,
    overwrite: bool = False,
) -> BatchResult:
    """Run every unfinished case of ``batch`` into ``out_root``; ``workers=0`` runs serially
    in this process (no dask).

    With the embedded local cluster, the cluster starts in a background thread while the load
    history and the meshes are built into the cache (:func:`_prebuild`), so the workers start
    solving at once instead of one meshing while the other waits on its lock.
    """
    from .cache import cache_root, checked_cache
    from .pipeline import check_stages, required_stages

    t0 = time.perf_counter()
    for case in batch.cases[:1]:
        check_stages(case, batch.stages)
    out_root = claim_batch_folder(out_root, batch.name, overwrite=overwrite, create=False)
    cache = checked_cache(cache_dir) if cache_dir is not None else cache_root()
    # connect before writing anything: an unreachable scheduler is one line, no output folder
    pre = case_status(out_root, batch.ids)
    todo = _order(batch, [i for i, cid in enumerate(batch.ids) if pre[cid] != "done"])
    client = cluster = None
    if workers != 0 and todo:
        if scheduler:
            client, cluster = _client(scheduler, workers, dashboard, batch.retries)
        else:
            from concurrent.futures import ThreadPoolExecutor

            names = required_stages(batch.cases[0], batch.stages)
            env = dict(os.environ)  # before the nannies add the worker settings to it
            with ThreadPoolExecutor(1, thread_name_prefix="ropefem-cluster") as ex:
                starting = ex.submit(_client, None, workers, dashboard, batch.retries, names)
                try:
                    _prebuild(batch, todo, cache, workers, env, progress)
                except BaseException:  # Ctrl-C while meshing: stop the cluster, then re-raise
                    if starting.exception() is None:
                        _close(*starting.result())
                    raise
                client, cluster = starting.result()
    closing: list[threading.Thread] = []

    def close_early() -> None:
        # every case is on disk: stop the cluster while the summary is written (~0.5 s)
        th = threading.Thread(target=_close, args=(client, cluster), name="ropefem-close", daemon=True)
        th.start()
        closing.append(th)

    try:
        return _run_batch(
            batch,
            out_root,
            cache,
            client,
            workers,
            t0,
            on_cases_done=close_early if client is not None else None,
            overwrite=overwrite,
        )
    finally:
        if closing:
            closing[0].join()
        else:
            _close(client, cluster)


def _close(client: Any, cluster: Any) -> None:
    if client is not None:
        client.close()
    if cluster is not None:
        cluster.close()


def _order(batch: Batch, pending: Sequence[int]) -> list[int]:
    """``pending`` case indices, round-robin over their meshes (in order of first appearance).

    The first cases the workers take then need different meshes, which they build in parallel;
    cases sharing a mesh come later and find it cached.  Within one mesh the expansion order is
    kept: case costs are not known in advance, and the scheduler hands each free worker the next
    case, so the end imbalance is at most one case.
    """
    from .pipeline import mesh_key

    groups: dict[str, list[int]] = {}
    for i in pending:
        groups.setdefault(mesh_key(batch.cases[i]), []).append(i)
    rounds = max((len(g) for g in groups.values()), default=0)
    return [g[r] for r in range(rounds) for g in groups.values() if r < len(g)]


def _prebuild(batch: Batch, todo: Sequence[int], cache: Path, lanes: int, env: dict[str, str], progress: bool) -> None:
    """Build the load history and every mesh the cases ``todo`` need into the cache, ``lanes``
    at a time, each in a fresh subprocess (while the local cluster starts).

    A subprocess, not this process: a mesh built here while the cluster started in a background
    thread came out different (52,414-52,554 instead of 52,419 tetrahedra for the 80 mm 1x6
    strand; measured), and the batch must give the serial run's results.  A failure is left to
    the case itself, which meshes again on its worker and reports the error with its retries.
    """
    import pickle
    import subprocess

    from .pipeline import mesh_key
    from .progress import status as say

    firsts: dict[str, int] = {}
    for i in todo:
        firsts.setdefault(mesh_key(batch.cases[i]), i)
    jobs = list(firsts.values())
    code = "import sys, pickle; from ropefem.batch import _prebuild_one; _prebuild_one(*pickle.load(sys.stdin.buffer))"
    running: list[subprocess.Popen] = []
    failed = 0
    try:
        for n, i in enumerate(jobs):
            while len(running) >= max(1, lanes):
                time.sleep(0.05)
                failed += sum(1 for p in running if p.poll() not in (None, 0))
                running = [p for p in running if p.poll() is None]
            p = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, env=env)
            running.append(p)
            show = progress and len(jobs) == 1  # one bar; several would interleave
            assert p.stdin is not None
            p.stdin.write(pickle.dumps((batch.cases[i], batch.stages, str(cache), show)))
            p.stdin.close()
        for p in running:
            failed += p.wait() != 0
        running = []
    finally:
        for p in running:  # interrupted: do not leave meshers behind
            p.kill()
            p.wait()
    if failed:
        say(f"batch: pre-building {failed} mesh(es) failed; their cases will retry and report it")


def _prebuild_one(case: dict[str, Any], stages: str, cache: str, progress: bool) -> None:
    """Subprocess body of :func:`_prebuild`: one case's load history and mesh, into the cache."""
    from .pipeline import _cached_history, _cached_mesh, has_duty_cycle, load_source

    if not progress:
        os.environ["ROPEFEM_QUIET"] = "1"
    if stages == "full" and has_duty_cycle(case):
        _cached_history(load_source(case), Path(cache), progress)
    _cached_mesh(case, Path(cache), progress)


def _run_batch(
    batch: Batch,
    out_root: Path,
    cache: Path,
    client: Any,
    workers: int,
    t0: float,
    on_cases_done: Callable[[], None] | None = None,
    overwrite: bool = False,
) -> BatchResult:
    from .progress import progress as bar
    from .progress import status as say

    out_root.mkdir(parents=True, exist_ok=True)
    with _batch_lock(out_root):
        claim_batch_folder(out_root, batch.name, overwrite=overwrite)  # again, under the lock
        _clean_stale(out_root)
        write_json(
            out_root / "batch.json",
            {
                "name": batch.name,
                "base_case": Path(os.path.relpath(batch.base_case, batch.path.parent)).as_posix(),
                "stages": batch.stages,
                "sweep": batch.sweep,
                "cases": [{"id": cid, "params": p, "dir": f"cases/{cid}"} for cid, p in zip(batch.ids, batch.params)],
            },
        )
        status = case_status(out_root, batch.ids)
        seen: set[str] = set()
        pending = []
        for i in _order(batch, range(len(batch.ids))):
            cid = batch.ids[i]
            if status[cid] != "done" and cid not in seen:  # identical cases collapse to one id
                seen.add(cid)
                pending.append(i)
        skipped = [cid for cid in batch.ids if status[cid] == "done"]
        manifest = out_root / "manifest.jsonl"
        _manifest_append(
            manifest,
            {
                "event": "batch",
                "name": batch.name,
                "n_cases": len(batch.ids),
                "n_pending": len(pending),
                "pid": os.getpid(),
                "t": time.time(),
            },
        )
        say(
            f"batch {batch.name}: {len(batch.ids)} cases, {len(set(batch.ids)) - len(pending)} finished before, "
            f"{len(pending)} to run"
        )
        tasks = [
            {
                "id": batch.ids[i],
                "case": batch.cases[i],
                "out_root": str(out_root),
                "cache_dir": str(cache),
                "stages": batch.stages,
                "render": batch.render,
            }
            for i in pending
        ]
        ran: list[str] = []
        failed: dict[str, str] = {}

        def record(cid: str, result: Any, error: BaseException | None) -> None:
            if error is None:
                if not result.get("skipped"):
                    ran.append(cid)
                _manifest_append(
                    manifest,
                    {
                        "event": "done",
                        "id": cid,
                        "time_s": result.get("time_s"),
                        "cpu_s": result.get("cpu_s"),
                        "pid": result.get("pid"),
                        "host": result.get("host"),
                        "usage": result.get("usage"),
                        "stage_s": result.get("stage_s"),
                        "t_start": result.get("t_start"),
                        "t_end": result.get("t_end"),
                        "skipped": bool(result.get("skipped")),
                        "recovered": bool(result.get("recovered")),
                        "t": time.time(),
                    },
                )
            else:
                msg = f"{type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''}"
                failed[cid] = msg
                _manifest_append(
                    manifest,
                    {
                        "event": "failed",
                        "id": cid,
                        "error": msg,
                        "t": time.time(),
                        "traceback": "".join(traceback.format_exception(error))[-4000:],
                    },
                )

        with bar(total=len(tasks), desc=f"batch {batch.name}", unit="case") as pbar:
            if tasks and (workers == 0 or client is None):
                for task in tasks:
                    for attempt in range(batch.retries + 1):
                        try:
                            record(task["id"], execute_case(task), None)
                            break
                        except Exception as exc:  # noqa: BLE001 - recorded, never lost
                            if attempt == batch.retries:
                                record(task["id"], None, exc)
                    pbar.update(1)
            elif tasks:
                from distributed import as_completed

                futs = client.map(
                    execute_case,
                    tasks,
                    key=[f"ropefem-case-{t['id']}" for t in tasks],
                    retries=batch.retries,
                    pure=False,
                )
                ids = {f.key: t["id"] for f, t in zip(futs, tasks)}
                for fut, res in as_completed(futs, with_results=True, raise_errors=False):
                    cid = ids[fut.key]
                    if fut.status == "error":
                        record(cid, None, _task_error(fut, res))
                    else:
                        record(cid, res, None)
                    fut.release()  # its result is on disk: a later worker loss must not recompute it
                    pbar.update(1)
                del futs
        if on_cases_done is not None:
            on_cases_done()
        csv_path, plots = write_summary(batch, out_root)
    final = case_status(out_root, batch.ids)
    return BatchResult(
        status=final,
        ran=ran,
        skipped=skipped,
        failed=failed,
        summary_csv=csv_path,
        plots=plots,
        wall_s=time.perf_counter() - t0,
    )
