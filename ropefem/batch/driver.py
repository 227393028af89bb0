"""Running a batch: order, locking, the serial and the dask paths, the result."""

from __future__ import annotations

import fcntl
import os
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..cache import cache_root, checked_cache
from ..folders import BATCH_LOCK, BusyError, check_apart, claim_batch_folder, recover_leftovers
from ..io import write_json
from ..pipeline import check_stages, mesh_key, required_stages
from ..progress import progress as bar
from ..progress import status as say
from .cluster import _client, _close, _task_error
from .manifest import _manifest_append, case_status
from .prebuild import _prebuild
from .spec import Batch
from .summary import write_summary
from .task import execute_case


@contextmanager
def _batch_lock(out_root: Path) -> Iterator[None]:

    fh = open(out_root / BATCH_LOCK, "a+")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.close()
        raise BusyError(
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

    t0 = time.perf_counter()
    for case in batch.cases[:1]:
        check_stages(case, batch.stages)
    out_root = claim_batch_folder(out_root, batch.name, overwrite=overwrite, create=False)
    cache = checked_cache(cache_dir) if cache_dir is not None else cache_root()
    check_apart(out_root, cache)
    # connect before writing anything: an unreachable scheduler is one line, no output folder
    pre = case_status(out_root, batch.ids)
    todo = _order(batch, [i for i, cid in enumerate(batch.ids) if pre[cid] != "done"])
    client = cluster = None
    if workers != 0 and todo:
        if scheduler:
            client, cluster = _client(scheduler, workers, dashboard, batch.retries)
        else:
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


def _order(batch: Batch, pending: Sequence[int]) -> list[int]:
    """``pending`` case indices, round-robin over their meshes (in order of first appearance).

    The first cases the workers take then need different meshes, which they build in parallel;
    cases sharing a mesh come later and find it cached.  Within one mesh the expansion order is
    kept: case costs are not known in advance, and the scheduler hands each free worker the next
    case, so the end imbalance is at most one case.
    """

    groups: dict[str, list[int]] = {}
    for i in pending:
        groups.setdefault(mesh_key(batch.cases[i]), []).append(i)
    rounds = max((len(g) for g in groups.values()), default=0)
    return [g[r] for r in range(rounds) for g in groups.values() if r < len(g)]


class _Recorder:
    """Records each finished case in the manifest (``done`` with its accounting, or ``failed``
    with the error) and in the lists the :class:`BatchResult` reports."""

    def __init__(self, manifest: Path):
        self.manifest = manifest
        self.ran: list[str] = []
        self.failed: dict[str, str] = {}

    def __call__(self, cid: str, result: Any, error: BaseException | None) -> None:
        if error is None:
            if not result.get("skipped"):
                self.ran.append(cid)
            keys = ("time_s", "cpu_s", "pid", "host", "usage", "stage_s", "t_start", "t_end")
            _manifest_append(
                self.manifest,
                {
                    "event": "done",
                    "id": cid,
                    **{k: result.get(k) for k in keys},
                    "skipped": bool(result.get("skipped")),
                    "recovered": bool(result.get("recovered")),
                    "t": time.time(),
                },
            )
            return
        msg = f"{type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''}"
        self.failed[cid] = msg
        _manifest_append(
            self.manifest,
            {
                "event": "failed",
                "id": cid,
                "error": msg,
                "t": time.time(),
                "traceback": "".join(traceback.format_exception(error))[-4000:],
            },
        )


def _run_serial(tasks: list[dict[str, Any]], retries: int, record: _Recorder, pbar: Any) -> None:
    """Each case in this process, retried ``retries`` times on an exception."""
    for task in tasks:
        for attempt in range(retries + 1):
            try:
                record(task["id"], execute_case(task), None)
                break
            except Exception as exc:  # noqa: BLE001 - recorded, never lost
                if attempt == retries:
                    record(task["id"], None, exc)
        pbar.update(1)


def _run_dask(client: Any, tasks: list[dict[str, Any]], retries: int, record: _Recorder, pbar: Any) -> None:
    """The cases on the dask cluster, recorded as they finish."""
    from distributed import as_completed

    futs = client.map(execute_case, tasks, key=[f"ropefem-case-{t['id']}" for t in tasks], retries=retries, pure=False)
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


def _pending(batch: Batch, status: dict[str, str]) -> list[int]:
    """Indices of the cases still to run, in run order; identical cases collapse to one id."""
    seen: set[str] = set()
    pending = []
    for i in _order(batch, range(len(batch.ids))):
        cid = batch.ids[i]
        if status[cid] != "done" and cid not in seen:
            seen.add(cid)
            pending.append(i)
    return pending


def _write_batch_json(batch: Batch, out_root: Path) -> None:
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

    out_root.mkdir(parents=True, exist_ok=True)
    with _batch_lock(out_root):
        claim_batch_folder(out_root, batch.name, overwrite=overwrite)  # again, under the lock
        _clean_stale(out_root)
        _write_batch_json(batch, out_root)
        status = case_status(out_root, batch.ids)
        pending = _pending(batch, status)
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
        record = _Recorder(manifest)
        with bar(total=len(tasks), desc=f"batch {batch.name}", unit="case") as pbar:
            if tasks and (workers == 0 or client is None):
                _run_serial(tasks, batch.retries, record, pbar)
            elif tasks:
                _run_dask(client, tasks, batch.retries, record, pbar)
        if on_cases_done is not None:
            on_cases_done()
        csv_path, plots = write_summary(batch, out_root)
    return BatchResult(
        status=case_status(out_root, batch.ids),
        ran=record.ran,
        skipped=skipped,
        failed=record.failed,
        summary_csv=csv_path,
        plots=plots,
        wall_s=time.perf_counter() - t0,
    )
