"""The whole pipeline for one strand case: dynamics -> mesh -> FE at the load levels -> fatigue.

Every artifact is cached by a content hash of exactly the inputs it depends on
(:func:`ropefem.cache.content_hash`), so a re-run — or another case of a batch that differs only
in the load — reuses the load history, the mesh and each level's solution:

=============  ==============================================================  ===================
artifact       key payload                                                     cache folder
=============  ==============================================================  ===================
load history   the validated machine case (without its file path), or the     ``loads/<key>/``
               bytes of ``duty_cycle.loads_csv``
mesh           ``[strand]``, ``[placement]``, ``[mesh]``                       ``mesh/`` (stage 2)
solution       mesh key + ``[material]``, ``[load]`` (force = level),          ``solutions/<key>/``
               ``[contact]``, ``[solver]``
=============  ==============================================================  ===================

Cached folders are sealed (size and SHA-256 of each file, :func:`ropefem.cache.seal`),
published atomically and built under an exclusive file lock per key, so concurrent batch
workers never build the same artifact twice nor read a half-written one, and a damaged entry
is rebuilt instead of used.  The output folder is one ropefem owns (:mod:`ropefem.folders`):
checked before any work, assembled under a temporary name beside ``out_dir`` and swapped into
place at the end, so a failed run leaves the old folder as it was, and invalid input (a
:class:`~ropefem.schema.CaseError`, raised before any stage writes) leaves nothing at all.

Stages are looked up in :data:`STAGES` (name -> ``"module:attribute"``) when used, so a build
without one of them stops with :class:`StageUnavailable` naming it instead of a traceback.
``$ROPEFEM_STAGES`` may name a module whose own ``STAGES`` dict overrides entries (used by the
tests to run the batch machinery with cheap stand-in stages).
"""

from .artifacts import _cached_history, _cached_mesh, _cached_solution, _read_loads_csv
from .keys import case_key, loads_key, mesh_key, solution_key, strip_timings
from .levels import LevelSummary
from .prepare import Prepared, load_machine, load_source, prepare
from .run import RUN_WRITES, RunResult, input_files, run, run_case
from .stages import STAGES, StageFailed, StageUnavailable, check_stages, get_stage, has_duty_cycle, required_stages
from .sweep import LoadSweep

__all__ = [
    "STAGES",
    "StageUnavailable",
    "StageFailed",
    "get_stage",
    "required_stages",
    "check_stages",
    "has_duty_cycle",
    "Prepared",
    "RunResult",
    "LevelSummary",
    "LoadSweep",
    "prepare",
    "run_case",
    "run",
    "mesh_key",
    "solution_key",
    "loads_key",
    "case_key",
    "strip_timings",
    "input_files",
    "load_source",
    "load_machine",
    "RUN_WRITES",
    "_cached_history",
    "_cached_mesh",
    "_cached_solution",
    "_read_loads_csv",
]
