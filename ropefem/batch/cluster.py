"""The embedded dask cluster: worker environment and settings, the client, task errors."""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from typing import Any

from ..pipeline import get_stage
from ..schema import Refused

#: malloc setting of the local workers (and of the benchmark's serial run): transparent huge
#: pages for glibc's heap.  SuperLU allocates its factors with malloc on every Newton step; with
#: 4 KiB pages that is ~2.1e5 page faults per 1x6 P1 case, with THP ~9e3, and the case takes
#: 10-20 % less CPU (measured, docs/benchmarks.md).  glibc >= 2.35; older ones ignore it.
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

    names = list(filter(None, os.environ.get("ROPEFEM_PRELOAD_STAGES", "").split(",")))
    for name in names:
        try:
            get_stage(name)
        except Exception:  # noqa: BLE001 - the case itself reports a missing stage
            pass
    if "build_problem" in names:
        # the FE stage's lazy imports and numba kernel loads (~0.9 s of a first case), done
        # while the client still builds the meshes (the workers wait for them anyway). Measured,
        # 8 x 18 s cases: the first case of each worker then costs what the others do and the
        # cases start no later; with 8 x 6 s cases (mesh ready sooner) it is about neutral. A
        # background thread instead was slower in the one run tried: the workers took their
        # first case 0.9 s later (the warm-up holds the GIL while the worker registers).
        try:
            from ..fem.warmup import warm_up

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
            raise Refused(
                "--scheduler",
                scheduler,
                "a running dask scheduler (dask scheduler; dask worker ADDRESS)",
                f"cannot connect ({type(exc).__name__})",
            ) from None
    config = _worker_config(retries)
    config["distributed.nanny.pre-spawn-environ"]["ROPEFEM_PRELOAD_STAGES"] = ",".join(stages)
    with dask.config.set(config):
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


def _close(client: Any, cluster: Any) -> None:
    if client is not None:
        client.close()
    if cluster is not None:
        cluster.close()
