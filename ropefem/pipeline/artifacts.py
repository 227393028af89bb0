"""Cached artifacts: the load history, the mesh and each level's solution, built under a lock per
key into sealed cache entries and reused while intact."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from dynamics.history import LoadHistory

from ..cache import check_entry, checked_cache, seal, staged
from ..fsops import file_lock
from ..io import write_json
from ..progress import status
from ..schema import CaseError
from .keys import loads_key, mesh_key, solution_key
from .stages import get_stage
from .sweep import LoadSweep


def _usable(folder: Path, required: tuple[str, ...], progress: bool) -> bool:
    """Whether the cache entry ``folder`` is complete and intact; a damaged one is said and removed
    (it is rebuilt by the caller)."""
    problem = check_entry(folder, required)
    if problem is None:
        return True
    if problem != "missing":
        if progress:
            status(f"cache: entry {folder.name} not used ({problem}); rebuilding it")
    return False


def _read_loads_csv(path: Path) -> Any:

    try:
        return LoadHistory.read_csv(path)
    except (ValueError, IndexError, OSError) as exc:
        raise CaseError(
            "duty_cycle.loads_csv",
            str(path),
            "a loads.csv written by ropefem dynamics",
            f"unreadable load history ({str(exc).splitlines()[0]})",
        ) from None


def _cached_history(source: dict[str, Any], cache: Path, progress: bool, publish: bool = True) -> tuple[Any, str, bool]:
    """The load history of ``source`` from the cache, simulating (or reading) it first if needed.

    ``publish=False``: a history not cached yet is not stored (the caller validates it first and
    then calls :func:`_publish_history`), so invalid input leaves the cache untouched.
    """
    key = loads_key(source)
    folder = cache / "loads" / key
    if _usable(folder, ("loads.csv",), progress):
        return _read_history(folder), key, True
    if not publish:
        with tempfile.TemporaryDirectory(prefix="ropefem-loads-") as tmp:
            return _read_history(_write_history(_compute_history(source, progress), Path(tmp))), key, False
    with file_lock(cache / "locks" / f"loads-{key}.lock"):
        if not _usable(folder, ("loads.csv",), progress):
            _publish_history(_compute_history(source, progress), key, cache)
    return _read_history(folder), key, False


def _compute_history(source: dict[str, Any], progress: bool) -> Any:
    if source["kind"] == "csv":
        return _read_loads_csv(Path(source["_path"]))
    return get_stage("simulate")(source["machine"], progress=progress)


def _write_history(hist: Any, folder: Path) -> Path:
    hist.write_csv(folder / "loads.csv")
    write_json(folder / "meta.json", hist.meta)
    return folder


def _read_history(folder: Path) -> Any:
    """Read back from the CSV even on a miss, so a cached and a fresh run use identical numbers."""

    meta = json.loads((folder / "meta.json").read_text()) if (folder / "meta.json").is_file() else {}
    return LoadHistory.read_csv(folder / "loads.csv", meta=meta)


def _publish_history(hist: Any, key: str, cache: Path) -> None:
    """Store the load history ``hist`` (keyed ``key``) in the cache, sealed."""
    folder = checked_cache(cache) / "loads" / key
    with file_lock(cache / "locks" / f"loads-{key}.lock"):
        if check_entry(folder, ("loads.csv",)) is not None:
            with staged(folder) as tmp:
                seal(_write_history(hist, tmp))


def _cached_mesh(case: dict[str, Any], cache: Path, progress: bool) -> tuple[Any, str, bool]:
    """(mesh, key, built): ``built`` is False when the mesh came from the cache."""
    key = mesh_key(case)
    # stage 2 caches under <cache>/meshes/ by its own geometry hash; the lock keeps concurrent
    # workers from meshing the same geometry twice (the second waits, then finds it cached)
    meshes = cache / "meshes"
    with file_lock(cache / "locks" / f"mesh-{key}.lock"):
        before = set(os.listdir(meshes)) if meshes.is_dir() else set()
        mesh = get_stage("build_mesh")(case, cache_dir=cache, progress=progress)
        after = set(os.listdir(meshes)) if meshes.is_dir() else set()
    return mesh, key, bool({n for n in after - before if not n.startswith(".")})


def _cached_solution(
    case: dict[str, Any],
    mesh: Any,
    force_N: float | None,
    cache: Path,
    progress: bool,
    sweep: LoadSweep | None = None,
) -> tuple[Path, str, bool]:
    """Folder holding ``solution.vtu``, ``results.json``, ``timings.json`` of one solve (of
    ``sweep``, the load sweep it belongs to, when given)."""
    key = solution_key(case, force_N)
    folder = cache / "solutions" / key
    hit = _usable(folder, ("results.json",), progress)
    if not hit:
        with file_lock(cache / "locks" / f"solution-{key}.lock"):
            if not _usable(folder, ("results.json",), progress):
                sol = (sweep or LoadSweep(case, mesh, progress)).solve(force_N)
                with staged(folder) as tmp:
                    get_stage("write_solution")(sol, tmp)
                    seal(tmp)
            else:
                hit = True
    return folder, key, hit
