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

from .cluster import MALLOC_TUNABLE, dask_setup, worker_environ
from .driver import BatchResult, _order, run_batch
from .manifest import case_status, read_manifest
from .prebuild import _prebuild, _prebuild_one
from .spec import BATCH_SPEC, MAX_CASES, Batch, load_batch, load_case_with, parse_value, set_key
from .summary import write_summary
from .task import execute_case

__all__ = [
    "Batch",
    "BATCH_SPEC",
    "MAX_CASES",
    "BatchResult",
    "load_batch",
    "load_case_with",
    "parse_value",
    "set_key",
    "execute_case",
    "run_batch",
    "case_status",
    "write_summary",
    "read_manifest",
    "worker_environ",
    "dask_setup",
    "MALLOC_TUNABLE",
    "_order",
    "_prebuild",
    "_prebuild_one",
]
